// Which of the kernel's lane types a build has: all six unless the build
// selects some (engine/CMakeLists.txt, IMROBUST_LANE_TYPES, defines
// IMROBUST_LANES_SELECTED and IMROBUST_LANES_<TYPE> for each one built).
#pragma once

#include <string>

#ifndef IMROBUST_LANES_SELECTED
#define IMROBUST_LANES_F64X1
#define IMROBUST_LANES_F64X8
#define IMROBUST_LANES_F64X16
#define IMROBUST_LANES_F32X1
#define IMROBUST_LANES_F32X16
#define IMROBUST_LANES_F32X32
#endif

namespace imr::engine {

inline bool lane_type_built(bool f64, int lanes) {
  bool built = false;
  if (f64) {
#ifdef IMROBUST_LANES_F64X1
    built = built || lanes == 1;
#endif
#ifdef IMROBUST_LANES_F64X8
    built = built || lanes == 8;
#endif
#ifdef IMROBUST_LANES_F64X16
    built = built || lanes == 16;
#endif
  } else {
#ifdef IMROBUST_LANES_F32X1
    built = built || lanes == 1;
#endif
#ifdef IMROBUST_LANES_F32X16
    built = built || lanes == 16;
#endif
#ifdef IMROBUST_LANES_F32X32
    built = built || lanes == 32;
#endif
  }
  return built;
}

// "double: 1, 8, 16; float: 1, 16, 32" for the full build.
inline std::string lane_types_built() {
  std::string s;
  for (const bool f64 : {true, false}) {
    std::string widths;
    for (int w : {1, 8, 16, 32})
      if (lane_type_built(f64, w)) widths += (widths.empty() ? "" : ", ") + std::to_string(w);
    if (!widths.empty()) s += (s.empty() ? "" : "; ") + std::string(f64 ? "double: " : "float: ") + widths;
  }
  return s;
}

}  // namespace imr::engine
