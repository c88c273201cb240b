"""What the paper shows and states, typed in from its text (Caro, Wenger, Bennis, Chablat,
*Sensitivity analysis of the Orthoglide*).

Everything here is the paper's, never ours: the report prints these values in "paper says"
columns beside its own results and uses them only to measure how far the two are apart.
No number of this module is ever used as an input of a computation or shown as a result.
"""

from __future__ import annotations

# Report figure number -> (LaTeX label in the paper's source, the paper's caption).
# The numbering is the order of the figures in the paper (docs/math.md#paper-reproduction uses it too).
FIGURES = {
    "1-3": (
        "orthoglide, schema-cinematique-jambe, Orthoglide-Workspace-Q1Q2",
        "Basic kinematic architecture of the Orthoglide; morphology of the i-th leg; "
        "Cartesian workspace C_u, points Q1 and Q2",
    ),
    "4": ("sensi-px-Cu", "Mean of sensitivity of p_x throughout C_u"),
    "5": ("sensi-py-Cu", "Mean of sensitivity of p_y throughout C_u"),
    "6": ("sensi-pz-Cu", "Mean of sensitivity of p_z throughout C_u"),
    "7": ("sensi-p-Cu", "Mean of sensitivity of p throughout C_u"),
    "8": ("influence-vardim-px", "Sensitivity of p_x to the variations in the 1st leg"),
    "9": ("influence-vardim-py", "Sensitivity of p_y to the variations in the 1st leg"),
    "10": ("influence-vardim-p", "Sensitivity of p to the variations in the 1st leg"),
    "11": ("influence_pxpypzp", "Global sensitivity of p, p_x, p_y, and p_z"),
    "12": ("rob-iso-sensi-px", "Sensitivity of p_x in the isotropic configuration"),
    "13": ("rob-iso-sensi-p", "Sensitivity of p in the isotropic configuration"),
    "14": ("rob-Q2-sensi-px", "Q2 configuration, sensitivity of p_x"),
    "15": ("rob-Q2-sensi-p", "Q2 configuration, sensitivity of p"),
    "16-20": (
        "OAi, AiBi, BiBijCij, CijCiP, parallelogramme",
        "Variations in the O-A_i, A_i-B_i, B_i-B_ij-C_ij, C_ij-C_i-P chains; variations in "
        "the i-th parallelogram (derivation sketches, not results)",
    ),
    "21a": (
        "deltar-vardim-varang (a)",
        "Sensitivity of the position of the end-effector along Q1Q2, (a): to dimensional variations",
    ),
    "21b": (
        "deltar-vardim-varang (b)",
        "Sensitivity of the position of the end-effector along Q1Q2, (b): to angular variations",
    ),
    "22a": (
        "deltatheta-vardim-varang (a)",
        "Sensitivity of the orientation of the end-effector along Q1Q2, (a): to dimensional variations",
    ),
    "22b": (
        "deltatheta-vardim-varang (b)",
        "Sensitivity of the orientation of the end-effector along Q1Q2, (b): to angular variations",
    ),
    "23a": ("calcul-deltap-deltatheta (a)", "Maximum position (a) errors of the end-effector along Q1Q2"),
    "23b": ("calcul-deltap-deltatheta (b)", "Maximum orientation (b) errors of the end-effector along Q1Q2"),
    "24": (
        "distr-Q1",
        "Repartition of the position error (a) and the orientation error (b) of the end-effector in Q1 configuration",
    ),
    "25": (
        "distr-iso",
        "Repartition of the position error (a) and the orientation error (b) of the "
        "end-effector in the isotropic configuration",
    ),
    "26": (
        "distr-Q2",
        "Repartition of the position error (a) and the orientation error (b) of the end-effector in Q2 configuration",
    ),
}

# The paper's words for each figure (paraphrased closely; what a reader should see).
SAYS = {
    "4-7": "The position of the end-effector is very sensitive to the position of A_i (a_i), the "
    "parallelogram lengths L_i, the joint lengths rho_i and r_i; it is little sensitive to the "
    "guide orientation errors h_i, k_i. p_x (p_y, p_z) is very sensitive to the parameters of "
    "leg 1 (2, 3), contrary to the others (symmetry of the architecture).",
    "8-10": "The coefficients of p_x, p_y and p to the leg-1 parameters are a minimum at the isotropic "
    "configuration O and a maximum at Q2.",
    "11": "The global sensitivities of p, p_x, p_y, p_z are a minimum at O and a maximum at Q2.",
    "12-13": "At O the position does not depend on h_i, k_i; p_x, p_y, p_z are decoupled (p_x depends "
    "only on leg 1, ...); the coefficients equal 1: variations are neither amplified nor "
    "compensated.",
    "14-15": "At Q2 p_x, p_y, p_z are coupled; the amplification is important: the coefficients of p "
    "are close to 2; the coefficient of L_1 is 1.9, so dL_1 = 10 um gives 19 um. Q2 was found "
    "numerically to be the most sensitive configuration to dimensional variations.",
    "21a": "The position is very sensitive to dL_i and de_ix; the influence of dl_i and dm_i is low and "
    "even negligible at O.",
    "21b": "dthAy and dthAz are the most influential angular errors on the position; the position is not "
    "sensitive to angular variations at O. dthAy = 1 deg gives about 4.8 mm at Q2.",
    "22a": "dl_i and dm_i are the only dimensional variations responsible for the orientation error; dl_i "
    "matters more than dm_i. dl = 10 um gives a position error of about 3 um at Q1 (the paper "
    "reads this off Fig. 22a, an orientation figure).",
    "22b": "At O only dl, dthAy and dgy turn the platform; Q2 is the most sensitive configuration.",
    "23": "With tolerances 0.05 mm and 0.03 deg, the maximum errors are a minimum at O and a maximum at "
    "Q2, where they equal 0.7 mm and 0.4 deg (worst case, unlikely).",
    "24-26": "pdfs of the position and orientation error norms at Q1, O, Q2 from more than three thousand "
    "sets of normally distributed geometric variations.",
}

# Numbers the paper states (its values, for the "paper says" columns only).
L1_COEFFICIENT_Q2 = 1.9  # "the sensitivity coefficient relating to L_1 is equal to 1.9"
DL1_10UM_ERROR_UM = 19.0  # "... equal to 19 um if dL_1 = 10 um"
COEFFICIENTS_Q2_CLOSE_TO = 2.0  # "the sensitivity coefficients of p are close to 2"
DTHAY_1DEG_Q2_MM = 4.8  # "dthAiy = 1 degree ... about 4.8 mm in Q2 configuration"
DL_10UM_Q1_UM = 3.0  # "dl_i equal to 10 um ... about 3 um in Q1 configuration"
WORST_POSITION_Q2_MM = 0.7  # "maximum position and orientation errors ... 0.7 mm"
WORST_ORIENTATION_Q2_DEG = 0.4  # "... and 0.4 deg"
TOL_LENGTH_MM = 0.05  # "length and angular tolerances are equal to 0.05 mm ..."
TOL_ANGLE_DEG = 0.03  # "... and 0.03 deg"
THRESHOLD_POSITION_MM = 0.3  # Table 1 thresholds
THRESHOLD_ORIENTATION_DEG = 0.25
TABLE1_POSES = ("Q1", "O", "Q2")
TABLE1_POSITION = (0.8468, 0.9683, 0.7276)  # Prob(||dp||_2 <= 0.3 mm) at Q1, isotropic, Q2
TABLE1_ORIENTATION = (0.9691, 0.9690, 0.9453)  # Prob(dtheta <= 0.25 deg)
TABLE1_SAMPLES = 3000  # "more than three thousands sets of geometric variations"
VTF_BOUNDS = (0.5, 2.0)  # velocity transmission factors bounded between 1/2 and 2 in C_u
