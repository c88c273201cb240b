// Exact worst case over the tolerance box (worst_case.hpp).
#include <pkmsens/worst_case.hpp>

#include <pkmsens/zonotope.hpp>

namespace pkmsens {

WorstCase worst_case(const Machine& machine, const Vec3& p, const Tolerances& tolerances) {
  const Mat6X X = error_map(machine, p, tolerances.parameters());
  const VecX& t = tolerances.values();
  WorstCase out;
  const ZonotopeMax zp = zonotope_max_norm(X.topRows<3>() * t.asDiagonal());
  const ZonotopeMax zo = zonotope_max_norm(X.bottomRows<3>() * t.asDiagonal());
  out.position = zp.value;
  out.orientation = zo.value;
  out.position_bounds = {zp.bound_sum, zp.bound_abs};
  out.orientation_bounds = {zo.bound_sum, zo.bound_abs};
  out.position_errors = zp.signs.cwiseProduct(t);
  out.orientation_errors = zo.signs.cwiseProduct(t);
  return out;
}

}  // namespace pkmsens
