#pragma once
// The binary interface between the core and a machine plugin (internal; docs/runtime-machines.md).
//
// A plugin is a shared library that `python -m derive --plugin FILE` (derive/plugin.py) compiles
// from one machine file: the machine's generated header (generated/pkmsens/gen/<name>.hpp, as
// derive writes it for a built-in machine) and the entry point below, which fills one
// PluginTable with the generated functions instantiated for every number type the core uses:
// double (the MachineCode table), the dual numbers of RealMachine (Dual<20>, Dual<1>) and the
// SIMD lanes of the exact model (one function per dispatch target). The core
// (src/plugin.cpp) loads it with dlopen, checks the ABI fields and registers the machine; from
// then on it is found exactly like a built-in machine, and runs the same instructions.
//
// This header and the ones it shares with the plugin (dual.hpp, exact_lanes.hpp, the SIMD
// kernels) are the plugin kit: installed under share/pkmsens/plugin-kit, hashed (kKitHash, the
// same SHA-256 in CMake and in derive/plugin.py), and a plugin built against another kit is
// refused.
#include <Eigen/Core>

#include "detail/dual.hpp"
#include "detail/exact_lanes.hpp"
#include <pkmsens/machine_code.hpp>

namespace pkmsens {
namespace detail {

// Raised whenever the layout of PluginTable or of a type it points at changes.
inline constexpr int kPluginAbi = 2;  // 2: ExactLaneProblem::nominal_chord (random stream 2)

template <int N>
using DualVec3 = Eigen::Matrix<Dual<N>, 3, 1>;
template <int N>
using DualMat3 = Eigen::Matrix<Dual<N>, 3, 3>;
template <int N>
using DualVec6 = Eigen::Matrix<Dual<N>, 6, 1>;
template <int N>
using DualMat6 = Eigen::Matrix<Dual<N>, 6, 6>;
template <int N>
using DualVec60 = Eigen::Matrix<Dual<N>, 60, 1>;
// The generated residual (MachineCode::residual) on dual numbers of N directions.
template <int N>
using DualResidual = void (*)(const DualVec3<N>&, const DualMat3<N>&, const DualVec3<N>&, const DualVec60<N>&,
                              const DualMat3<N>*, const Dual<N>*, DualVec6<N>*, DualMat6<N>*);

#if defined(__GNUC__) || defined(__clang__)
#define PKMSENS_FLATTEN __attribute__((flatten))
#else
#define PKMSENS_FLATTEN
#endif

// The residual alone on dual numbers: Fn (a machine's generated residual<Dual<N>>) inlined with
// dg_dx = nullptr, so that the terms of its Jacobian, never wanted on dual numbers, are compiled
// out (a fifth of the code and of the compile time; the residual's operations are unchanged).
template <int N, auto Fn>
PKMSENS_FLATTEN void dual_residual_only(const DualVec3<N>& p, const DualMat3<N>& Rp, const DualVec3<N>& rho,
                                        const DualVec60<N>& e, const DualMat3<N>* rot, const Dual<N>* dims,
                                        DualVec6<N>* g, DualMat6<N>*) {
  Fn(p, Rp, rho, e, rot, dims, g, nullptr);
}

// The generated residual of one machine on dual numbers: 20 directions (one per raw error of a
// leg) and 1 direction (rho_i), without dg_dx (dual_residual_only). Built-in machines:
// src/real_machine.cpp's table; plugins: their PluginTable.
struct Differentiable {
  const MachineCode* code;
  DualResidual<20> residual20;
  DualResidual<1> residual1;
};

// The exact model's lane kernel of one machine for one dispatch target.
using LaneKernel = void (*)(const ExactLaneProblem& problem);

// What a plugin's entry point returns. The first five fields are checked before any other is
// read: a plugin of another ABI, kit or build of the core is refused with a message.
struct PluginTable {
  int abi;                    // kPluginAbi
  int sizeof_table;           // sizeof(PluginTable)
  int sizeof_code;            // sizeof(MachineCode)
  int sizeof_lane_problem;    // sizeof(ExactLaneProblem)
  const char* kit_hash;       // the kit's SHA-256 (hex) the plugin was compiled against
  const char* source_sha256;  // SHA-256 of the machine file's bytes
  Differentiable differentiable;
  // Lane kernels for sse2 (W = 2), avx2 (W = 4), avx512 (W = 8); null when not compiled (e.g.
  // off x86-64): the exact model then uses the scalar path, with the same results.
  LaneKernel lanes[3];
};

}  // namespace detail
}  // namespace pkmsens

// The entry point every plugin defines (extern "C", the only symbol it exports).
#define PKMSENS_PLUGIN_ENTRY pkmsens_machine_plugin_v1
