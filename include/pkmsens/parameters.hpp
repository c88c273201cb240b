#pragma once
/// \file
/// Parameter sets, their labels and the maps between them (docs/math.md#linkage-method, #raw-errors, #closed-forms).
#include <string>
#include <vector>

#include <pkmsens/types.hpp>

namespace pkmsens {

/// 18 linkage parameters: leg by leg (a, h, k, rho, L, r) -> "a1 h1 k1 rho1 L1 r1 a2 ...".
const std::vector<std::string>& linkage_parameters();
/// 60 raw errors, docs/math.md#raw-errors: leg by leg dax day daz drho dthAx dthAy dthAz db dthBx dthBy dthBz
/// dL1 dL2 dc dthCx dthCy dthCz dCx dCy dCz, with the leg number appended ("dthAy2", "dL11").
const std::vector<std::string>& raw_parameters();
/// 33 position parameters of J: leg by leg dL dex dey dez dthAx dthAy dthAz dl dm dgx dgy.
const std::vector<std::string>& position_parameters();
/// 18 orientation parameters of J_theta: leg by leg dl dm dthAx dthAy dgx dgy.
const std::vector<std::string>& orientation_parameters();
/// Whether a raw parameter is an angle (rad) rather than a length (mm).
bool raw_parameter_is_angle(int k);
/// Whether the k-th of the 33 position parameters (position_parameters()) is an angle.
bool position_parameter_is_angle(int k);
/// Whether the k-th of the 18 orientation parameters (orientation_parameters()) is an angle.
bool orientation_parameter_is_angle(int k);

/// Linear maps from the 60 raw errors to the paper's combined parameters:
/// de_i = da_i + drho_i e_1 - dC_i, dgamma_i = dthB_i - dthC_i, dm_i = db_i - dc_i,
/// dl_i = dL_i1 - dL_i2, dL_i = (dL_i1 + dL_i2) / 2.
const Mat33x60& M33();
/// The 18 orientation parameters as combinations of the 60 raw errors (rows of M33 that drive J_theta).
const Mat18x60& M18();

}  // namespace pkmsens
