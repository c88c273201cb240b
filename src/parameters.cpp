#include <pkmsens/parameters.hpp>

#include <array>

#include <pkmsens/checks.hpp>
#include <pkmsens/machine_code.hpp>

namespace pkmsens {
namespace {

std::vector<std::string> per_leg(const std::vector<std::string>& names) {
  std::vector<std::string> out;
  for (int leg = 1; leg <= 3; ++leg)
    for (const auto& n : names) out.push_back(n + std::to_string(leg));
  return out;
}

const std::vector<std::string> kRaw = {"dax",   "day",   "daz",   "drho",  "dthAx", "dthAy", "dthAz",
                                       "db",    "dthBx", "dthBy", "dthBz", "dL1",   "dL2",   "dc",
                                       "dthCx", "dthCy", "dthCz", "dCx",   "dCy",   "dCz"};
const std::vector<std::string> kPosition = {"dL",    "dex", "dey", "dez", "dthAx", "dthAy",
                                            "dthAz", "dl",  "dm",  "dgx", "dgy"};
const std::vector<std::string> kOrientation = {"dl", "dm", "dthAx", "dthAy", "dgx", "dgy"};

bool is_angle_label(const std::string& s) { return s.rfind("dth", 0) == 0 || s.rfind("dg", 0) == 0; }

}  // namespace

const std::vector<std::string>& linkage_parameters() {
  static const auto v = per_leg({"a", "h", "k", "rho", "L", "r"});
  return v;
}
const std::vector<std::string>& raw_parameters() {
  static const auto v = per_leg(kRaw);
  return v;
}
const std::vector<std::string>& position_parameters() {
  static const auto v = per_leg(kPosition);
  return v;
}
const std::vector<std::string>& orientation_parameters() {
  static const auto v = per_leg(kOrientation);
  return v;
}
bool raw_parameter_is_angle(int k) {
  detail::check_index(k, kNumRaw, "k (raw parameter index)");
  return is_angle_label(kRaw[k % kRawPerLeg]);
}
bool position_parameter_is_angle(int k) {
  detail::check_index(k, 33, "k (position parameter index)");
  return is_angle_label(kPosition[k % 11]);
}
bool orientation_parameter_is_angle(int k) {
  detail::check_index(k, 18, "k (orientation parameter index)");
  return is_angle_label(kOrientation[k % 6]);
}

const Mat33x60& M33() {
  static const Mat33x60 M = [] {
    Mat33x60 m = Mat33x60::Zero();
    for (int i = 0; i < 3; ++i) {
      const int r = 11 * i, c = kRawPerLeg * i;
      m(r + 0, c + raw::dL1) = 0.5;  // dL
      m(r + 0, c + raw::dL2) = 0.5;
      for (int a = 0; a < 3; ++a) {  // de = da + drho e1 - dC
        m(r + 1 + a, c + raw::da + a) = 1;
        m(r + 1 + a, c + raw::dC + a) = -1;
        m(r + 4 + a, c + raw::dthA + a) = 1;  // dthA
      }
      m(r + 1, c + raw::drho) = 1;
      m(r + 7, c + raw::dL1) = 1;  // dl
      m(r + 7, c + raw::dL2) = -1;
      m(r + 8, c + raw::db) = 1;  // dm
      m(r + 8, c + raw::dc) = -1;
      for (int a = 0; a < 2; ++a) {  // dgx, dgy
        m(r + 9 + a, c + raw::dthB + a) = 1;
        m(r + 9 + a, c + raw::dthC + a) = -1;
      }
    }
    return m;
  }();
  return M;
}

const Mat18x60& M18() {
  static const Mat18x60 M = [] {
    // Orientation parameters are rows (dl, dm, dthAx, dthAy, dgx, dgy) of the 33-set.
    static constexpr std::array<int, 6> from33 = {7, 8, 4, 5, 9, 10};
    Mat18x60 m;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 6; ++k) m.row(6 * i + k) = M33().row(11 * i + from33[k]);
    return m;
  }();
  return M;
}

}  // namespace pkmsens
