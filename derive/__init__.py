"""Symbolic derivation of the pkmsens machine models and C++ code generation.

Data flows one way: a machine file (machines/*.toml) is read and validated
(:mod:`derive.machine`), its kinematic models are derived with sympy
(:mod:`derive.model`) and printed as Eigen C++ headers (:mod:`derive.emit`) into
``generated/pkmsens/gen``. Run ``python -m derive --help``.
"""
