#include "plots/contour.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "plots/error.h"

namespace imr::plots {
namespace {

// A crossing lies on one grid edge; edges are named so that the two squares
// sharing an edge agree on the name, which is how segments get joined.
std::uint64_t edge_key(std::size_t ix, std::size_t iy, bool vertical) {
  return (static_cast<std::uint64_t>(iy) << 33) | (static_cast<std::uint64_t>(ix) << 1) |
         (vertical ? 1u : 0u);
}

struct Crossing {
  double x, y;
};

struct Segment {
  std::uint64_t from, to;
};

}  // namespace

std::vector<Polyline> contour_lines(std::span<const double> x, std::span<const double> y,
                                    std::span<const double> values, double level) {
  const std::size_t nx = x.size(), ny = y.size();
  if (values.size() != nx * ny)
    throw PlotError("contour: values has " + std::to_string(values.size()) + " entries, grid is " +
                    std::to_string(nx) + "x" + std::to_string(ny));
  std::vector<Polyline> lines;
  if (nx < 2 || ny < 2 || !std::isfinite(level)) return lines;
  const auto v = [&](std::size_t ix, std::size_t iy) { return values[iy * nx + ix]; };

  std::unordered_map<std::uint64_t, Crossing> crossings;
  std::vector<Segment> segments;

  // Point where the level crosses the edge between two nodes.
  const auto crossing_on = [&](std::size_t ix, std::size_t iy, bool vertical) {
    const std::uint64_t key = edge_key(ix, iy, vertical);
    if (!crossings.count(key)) {
      const std::size_t jx = vertical ? ix : ix + 1, jy = vertical ? iy + 1 : iy;
      const double a = v(ix, iy), b = v(jx, jy);
      const double t = a == b ? 0.5 : (level - a) / (b - a);
      crossings[key] = {x[ix] + t * (x[jx] - x[ix]), y[iy] + t * (y[jy] - y[iy])};
    }
    return key;
  };

  for (std::size_t iy = 0; iy + 1 < ny; ++iy) {
    for (std::size_t ix = 0; ix + 1 < nx; ++ix) {
      const double c00 = v(ix, iy), c10 = v(ix + 1, iy), c11 = v(ix + 1, iy + 1),
                   c01 = v(ix, iy + 1);
      if (!std::isfinite(c00) || !std::isfinite(c10) || !std::isfinite(c11) || !std::isfinite(c01))
        continue;
      const int index = (c00 >= level ? 1 : 0) | (c10 >= level ? 2 : 0) | (c11 >= level ? 4 : 0) |
                        (c01 >= level ? 8 : 0);
      if (index == 0 || index == 15) continue;
      // Edges of the square: bottom (y = y[iy]), right, top, left.
      const auto bottom = [&] { return crossing_on(ix, iy, false); };
      const auto right = [&] { return crossing_on(ix + 1, iy, true); };
      const auto top = [&] { return crossing_on(ix, iy + 1, false); };
      const auto left = [&] { return crossing_on(ix, iy, true); };
      const bool centre_high = (c00 + c10 + c11 + c01) / 4 >= level;
      switch (index) {
        case 1: case 14: segments.push_back({left(), bottom()}); break;
        case 2: case 13: segments.push_back({bottom(), right()}); break;
        case 3: case 12: segments.push_back({left(), right()}); break;
        case 4: case 11: segments.push_back({right(), top()}); break;
        case 6: case 9: segments.push_back({bottom(), top()}); break;
        case 7: case 8: segments.push_back({left(), top()}); break;
        case 5:  // c00 and c11 high
          if (centre_high) {
            segments.push_back({left(), top()});
            segments.push_back({bottom(), right()});
          } else {
            segments.push_back({left(), bottom()});
            segments.push_back({right(), top()});
          }
          break;
        case 10:  // c10 and c01 high
          if (centre_high) {
            segments.push_back({left(), bottom()});
            segments.push_back({right(), top()});
          } else {
            segments.push_back({left(), top()});
            segments.push_back({bottom(), right()});
          }
          break;
      }
    }
  }

  // Each crossing touches at most two segments; walk the chains.
  std::unordered_map<std::uint64_t, std::array<int, 2>> touching;
  for (int s = 0; s < static_cast<int>(segments.size()); ++s) {
    for (std::uint64_t end : {segments[s].from, segments[s].to}) {
      auto [it, inserted] = touching.try_emplace(end, std::array<int, 2>{-1, -1});
      (it->second[0] < 0 ? it->second[0] : it->second[1]) = s;
    }
  }
  std::vector<bool> used(segments.size(), false);
  const auto other_segment = [&](std::uint64_t at, int s) {
    const auto& pair = touching[at];
    return pair[0] == s ? pair[1] : pair[0];
  };
  const auto walk = [&](int s, std::uint64_t from) {
    std::vector<std::uint64_t> chain{from};
    while (s >= 0 && !used[s]) {
      used[s] = true;
      const std::uint64_t next = segments[s].from == from ? segments[s].to : segments[s].from;
      chain.push_back(next);
      s = other_segment(next, s);
      from = next;
    }
    return chain;
  };
  const auto emit = [&](const std::vector<std::uint64_t>& chain) {
    Polyline line;
    for (std::uint64_t key : chain) {
      line.x.push_back(crossings[key].x);
      line.y.push_back(crossings[key].y);
    }
    lines.push_back(std::move(line));
  };
  // Open chains first (start at a crossing with one segment), then loops.
  for (int s = 0; s < static_cast<int>(segments.size()); ++s) {
    if (used[s]) continue;
    for (std::uint64_t end : {segments[s].from, segments[s].to}) {
      if (!used[s] && other_segment(end, s) < 0) emit(walk(s, end));
    }
  }
  for (int s = 0; s < static_cast<int>(segments.size()); ++s)
    if (!used[s]) emit(walk(s, segments[s].from));
  return lines;
}

}  // namespace imr::plots
