// Test terrains built from formulas (plane, ramp, step, wall, sine hills, noise): the one helper
// every test uses to make maps.
#pragma once

#include <cmath>
#include <functional>
#include <random>

#include "trg/terrain.hpp"

namespace trg::test {

/// A map of `size_x` x `size_y` metres at `res` [m] whose north-west corner is (0, size_y),
/// with height f(x, y) at each cell centre.
inline ElevationMap make_map(double size_x, double size_y, double res,
                             const std::function<double(double, double)>& f) {
  const int cols = static_cast<int>(std::lround(size_x / res));
  const int rows = static_cast<int>(std::lround(size_y / res));
  ElevationMap m(rows, cols, res, 0.0, rows * res);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const Point2 p = m.center_of({r, c});
      m.at(r, c) = static_cast<float>(f(p.x, p.y));
    }
  return m;
}

/// Flat ground at height z0.
inline ElevationMap flat(double size = 10.0, double res = 0.05, double z0 = 0.0) {
  return make_map(size, size, res, [=](double, double) { return z0; });
}

/// A plane tilted by `theta` [rad] that rises towards the azimuth `azimuth` [rad] (0 = east).
inline ElevationMap tilted_plane(double theta, double azimuth = 0.0, double size = 10.0, double res = 0.05) {
  const double t = std::tan(theta), cx = std::cos(azimuth), sy = std::sin(azimuth);
  return make_map(size, size, res, [=](double x, double y) { return t * (x * cx + y * sy); });
}

/// Flat ground with a step of `height` [m] along the line x = x_step.
inline ElevationMap step(double height, double x_step = 5.0, double size = 10.0, double res = 0.05) {
  return make_map(size, size, res, [=](double x, double) { return x >= x_step ? height : 0.0; });
}

/// Flat ground with a wall `thickness` wide and `height` high centred on x = x_wall, from
/// y = y0 to y = y1 (the whole map height by default).
inline ElevationMap wall(double height, double x_wall = 5.0, double thickness = 0.3, double size = 10.0,
                         double res = 0.05, double y0 = -1e9, double y1 = 1e9) {
  return make_map(size, size, res, [=](double x, double y) {
    return (std::abs(x - x_wall) <= thickness / 2 && y >= y0 && y <= y1) ? height : 0.0;
  });
}

/// Sine hills: amplitude `amp` [m], wavelength `wavelength` [m] in x and y.
inline ElevationMap sine_hills(double amp, double wavelength, double size = 20.0, double res = 0.05) {
  const double k = 2.0 * M_PI / wavelength;
  return make_map(size, size, res, [=](double x, double y) { return amp * std::sin(k * x) * std::sin(k * y); });
}

/// Adds uniform noise in [-amp, amp] [m] (seeded) to every known cell.
inline void add_noise(ElevationMap& m, double amp, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amp, amp);
  for (float& h : m.heights())
    if (!std::isnan(h)) h = static_cast<float>(h + u(rng));
}

/// Marks every cell whose centre lies in the box [x0, x1] x [y0, y1] unknown.
inline void make_unknown(ElevationMap& m, double x0, double y0, double x1, double y1) {
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      const Point2 p = m.center_of({r, c});
      if (p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1) m.at(r, c) = std::nanf("");
    }
}

/// The square window of half-width `half` [m] of `truth` around p: what a robot's local
/// elevation map would hold.
inline ElevationMap window_of(const ElevationMap& truth, Point2 p, double half) {
  return truth.crop(Box::around(p, half));
}

}  // namespace trg::test
