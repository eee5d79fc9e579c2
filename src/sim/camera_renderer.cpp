#include "engram/sim/camera_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engram/io/tum_rgbd.hpp"
#include "engram/sim/random.hpp"

namespace engram::sim {
namespace {

// A fast, well-mixed hash of the texture coordinates (deterministic everywhere).
std::uint64_t mix(std::uint64_t x) {
  return splitMix64(x);
}

std::uint64_t hash(std::uint64_t seed, std::int64_t a, std::int64_t b, std::int64_t c = 0) {
  return mix(seed ^ mix(static_cast<std::uint64_t>(a) ^
                        mix(static_cast<std::uint64_t>(b) ^ mix(static_cast<std::uint64_t>(c)))));
}

double unit(std::uint64_t h) {
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

cv::Vec3b shade(std::uint64_t h, double brightness) {
  const auto channel = [&](int shift) {
    const double base = 60.0 + 150.0 * unit(mix(h + static_cast<std::uint64_t>(shift)));
    return static_cast<unsigned char>(std::clamp(base * brightness, 0.0, 255.0));
  };
  return {channel(0), channel(1), channel(2)};
}

cv::Vec3b scaled(cv::Vec3b colour, double factor) {
  for (int c = 0; c < 3; ++c)
    colour[c] = static_cast<unsigned char>(std::clamp(colour[c] * factor, 0.0, 255.0));
  return colour;
}

// A pale tint of a colour: the muted paints of a building's walls.
cv::Vec3b tint(std::uint64_t h, double grey, double spread) {
  cv::Vec3b colour;
  for (int c = 0; c < 3; ++c) {
    const double value = grey + spread * (2.0 * unit(mix(h + static_cast<std::uint64_t>(c))) - 1.0);
    colour[c] = static_cast<unsigned char>(std::clamp(value, 0.0, 255.0));
  }
  return colour;
}

// Smooth value noise in [0, 1): hashed lattice values bilinearly interpolated, so that painted
// surfaces are mottled without the sharp corners a feature detector would latch on to.
double valueNoise(std::uint64_t seed, std::int64_t surface, double u, double z, double cell) {
  const double fu = u / cell, fz = z / cell;
  const auto iu = static_cast<std::int64_t>(std::floor(fu));
  const auto iz = static_cast<std::int64_t>(std::floor(fz));
  const double su = fu - iu, sz = fz - iz;
  const auto at = [&](std::int64_t a, std::int64_t b) {
    return unit(hash(seed, surface, iu + a, (iz + b) * 7919));
  };
  return (1 - sz) * ((1 - su) * at(0, 0) + su * at(1, 0)) +
         sz * ((1 - su) * at(0, 1) + su * at(1, 1));
}

// Along every wall, a bay every 6 m holds a poster at [1.0, 2.2] m and may hold an item of that
// wall alone in [2.8, 5.8] m.
constexpr double kBay = 6.0;

// Posters: three designs, chosen by the bay's index only, so the same poster hangs on many
// walls (perceptual aliasing, as the paper's repeated doors and posters).
bool poster(std::uint64_t seed, double u, double along, double z, cv::Vec3b& colour) {
  if (along <= 1.0 || along >= 2.2 || z <= 0.9 || z >= 1.9) return false;
  const auto design = static_cast<std::int64_t>(std::floor(u / kBay)) % 3;
  const auto cu = static_cast<std::int64_t>(std::floor((along - 1.0) / 0.15));
  const auto cz = static_cast<std::int64_t>(std::floor((z - 0.9) / 0.15));
  colour = shade(hash(seed + 7, design, cu, cz), 1.0);
  return true;
}

// The item of one bay, seen nowhere else: a framed mosaic picture or a notice board with
// sheets of paper on it, of random size and place; about 40 % of the bays are left bare.
bool uniqueItem(std::uint64_t seed, int wall, std::int64_t bay, double along, double z,
                cv::Vec3b& colour) {
  const std::uint64_t item = hash(seed + 17, wall, bay);
  if (unit(item) < 0.4) return false;
  const double width = 0.5 + 1.0 * unit(mix(item + 1));
  const double tall = 0.4 + 0.5 * unit(mix(item + 2));
  const double left = 2.8 + (3.0 - width) * unit(mix(item + 3));
  const double bottom = 0.8 + 0.6 * unit(mix(item + 4));
  const double x = along - left, y = z - bottom;
  if (x < 0.0 || x > width || y < 0.0 || y > tall) return false;
  if (unit(mix(item + 5)) < 0.5) {  // a picture: a dark frame around a mosaic
    if (x < 0.04 || x > width - 0.04 || y < 0.04 || y > tall - 0.04) {
      colour = {30, 35, 45};
      return true;
    }
    const double cell = 0.06 + 0.08 * unit(mix(item + 6));
    colour = shade(hash(item, static_cast<std::int64_t>(std::floor(x / cell)),
                        static_cast<std::int64_t>(std::floor(y / cell))),
                   1.0);
    return true;
  }
  colour = {70, 110, 150};  // cork
  const int sheets = 2 + static_cast<int>(4 * unit(mix(item + 7)));
  for (int k = 0; k < sheets; ++k) {  // A4 sheets, each with lines of text
    const std::uint64_t sheet = hash(item, k, 99);
    const double sx = (width - 0.21) * unit(mix(sheet + 1));
    const double sy = (tall - 0.3) * unit(mix(sheet + 2));
    if (x < sx || x > sx + 0.21 || y < sy || y > sy + 0.3) continue;
    const double line = (sy + 0.3 - y) / 0.02;  // from the top, in lines of 2 cm
    const bool text = line > 2.0 && line < 13.0 && std::fmod(line, 1.0) < 0.45 && x - sx > 0.02 &&
                      x - sx < 0.19 - 0.1 * unit(hash(sheet, static_cast<std::int64_t>(line), 3));
    colour = text ? cv::Vec3b(40, 40, 40) : cv::Vec3b(235, 240, 240);
  }
  return true;
}

// A wall as painted plaster: the wall's own paint, faintly mottled, a dark skirting board, and
// the posters and items of its bays.
cv::Vec3b wallColour(std::uint64_t seed, int wall, double u, double z) {
  const double along = u - kBay * std::floor(u / kBay);
  cv::Vec3b colour;
  if (poster(seed, u, along, z, colour)) return colour;
  if (uniqueItem(seed, wall, static_cast<std::int64_t>(std::floor(u / kBay)), along, z, colour))
    return colour;
  if (z < 0.1) return {45, 50, 55};  // skirting board
  const cv::Vec3b paint = tint(hash(seed + 19, wall, 0), 175.0, 30.0);
  return scaled(paint, 0.92 + 0.16 * valueNoise(seed + 23, wall, u, z, 0.3));
}

// Floor: 0.6 m tiles of two close shades, the same everywhere (its corners all look alike).
cv::Vec3b floorColour(std::uint64_t seed, double x, double y) {
  const auto tx = static_cast<std::int64_t>(std::floor(x / 0.6));
  const auto ty = static_cast<std::int64_t>(std::floor(y / 0.6));
  const double light = ((tx + ty) % 2 == 0) ? 0.85 : 0.95;
  return scaled(tint(seed + 2, 150.0, 10.0), light + 0.03 * unit(hash(seed + 2, tx, ty)));
}

// Ceiling: 1.2 m off-white tiles, a lamp in every third.
cv::Vec3b ceilingColour(std::uint64_t seed, double x, double y) {
  const auto tx = static_cast<std::int64_t>(std::floor(x / 1.2));
  const auto ty = static_cast<std::int64_t>(std::floor(y / 1.2));
  const double fx = x / 1.2 - std::floor(x / 1.2);
  const double fy = y / 1.2 - std::floor(y / 1.2);
  const bool lamp = fx > 0.3 && fx < 0.7 && fy > 0.4 && fy < 0.6 && (tx + ty) % 3 == 0;
  if (lamp) return {250, 250, 250};
  return scaled(cv::Vec3b(205, 210, 210), 0.95 + 0.05 * unit(hash(seed + 3, tx, ty)));
}

// Door frames and name plates, identical at every door (perceptual aliasing): `edge` is the
// distance along the wall from the nearest door edge, metres.
bool doorSurround(std::uint64_t seed, double edge, double z, cv::Vec3b& colour) {
  constexpr double kFrame = 0.12;
  if (edge < kFrame && z < 2.1) {
    const double grain = unit(hash(seed + 11, static_cast<std::int64_t>(std::floor(z / 0.05)), 0));
    colour = cv::Vec3b(static_cast<unsigned char>(40 + 30 * grain),
                       static_cast<unsigned char>(60 + 30 * grain),
                       static_cast<unsigned char>(90 + 40 * grain));
    return true;
  }
  if (edge > 0.3 && edge < 0.5 && z > 1.4 && z < 1.6) {  // the name plate
    const auto cu = static_cast<std::int64_t>(std::floor((edge - 0.3) / 0.04));
    const auto cz = static_cast<std::int64_t>(std::floor((z - 1.4) / 0.04));
    colour = shade(hash(seed + 13, cu, cz), 1.2);
    return true;
  }
  return false;
}

}  // namespace

CameraModel defaultCamera() {
  CameraModel camera;
  camera.fx = 525.0;
  camera.fy = 525.0;
  camera.cx = 319.5;
  camera.cy = 239.5;
  camera.image_size = cv::Size(640, 480);
  camera.T_robot_camera =
      io::defaultRobotToOpticalTransform();  // z_c = x_r, x_c = -y_r, y_c = -z_r
  camera.T_robot_camera.translation() = Eigen::Vector3d(0.0, 0.0, 0.6);
  return camera;
}

// A photograph on a wall: it spans the wall's height and repeats along it.
static cv::Vec3b photoColour(const cv::Mat& photo, double u, double z, double height) {
  const double width_m = height * photo.cols / photo.rows;
  const double along = u / width_m - std::floor(u / width_m);
  const int column = std::clamp(static_cast<int>(along * photo.cols), 0, photo.cols - 1);
  const int row = std::clamp(static_cast<int>((1.0 - z / height) * photo.rows), 0, photo.rows - 1);
  return photo.at<cv::Vec3b>(row, column);
}

RgbdImages renderRgbd(const WallRayCaster& caster, const Transform& T_world_robot,
                      const CameraModel& camera, const DepthModel& depth_model,
                      std::uint64_t texture_seed, Random* random,
                      const std::vector<cv::Mat>* photos) {
  const bool use_photos = photos != nullptr && !photos->empty();
  const FloorPlan& plan = caster.plan();
  const Transform T_world_camera = T_world_robot * camera.T_robot_camera;
  const Eigen::Matrix3d& R = T_world_camera.linear();
  const Eigen::Vector3d o = T_world_camera.translation();
  const int width = camera.image_size.width;
  const int height = camera.image_size.height;
  RgbdImages images{cv::Mat(height, width, CV_8UC3), cv::Mat(height, width, CV_16UC1)};
  // Walls are cast across the whole plan (planar metres): a corridor's far end is seen, even
  // beyond the depth range.
  const double far = plan.bounds().diagonal().norm() + 1.0;

  // A level camera (its y axis vertical) sees one horizontal direction per image column: cast
  // the walls once per column. Otherwise, once per pixel.
  const bool level = std::abs(std::abs(R.col(1).z()) - 1.0) < 1e-9;
  std::optional<WallHit> column_hit;
  for (int u = 0; u < width; ++u) {
    for (int v = 0; v < height; ++v) {
      const Eigen::Vector3d ray_camera((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy,
                                       1.0);
      const Eigen::Vector3d d = R * ray_camera;  // world ray; its camera-z component is 1
      const double horizontal = d.head<2>().norm();
      double s = std::numeric_limits<double>::infinity();  // along d: s is the optical depth
      cv::Vec3b colour(0, 0, 0);
      if (horizontal > 1e-12) {
        if (!level || v == 0) column_hit = caster.cast(o.head<2>(), d.head<2>() / horizontal, far);
        if (column_hit) {
          const double s_wall = column_hit->distance / horizontal;
          const double z = o.z() + s_wall * d.z();
          if (z >= 0.0 && z <= plan.height) {
            s = s_wall;
            const WallSegment& segment = plan.walls[static_cast<std::size_t>(column_hit->segment)];
            const int wall = segment.wall;
            const double length = (segment.b - segment.a).norm();
            const double from_start = column_hit->u - segment.u0;
            const double edge = std::min(segment.starts_at_door ? from_start : 1e9,
                                         segment.ends_at_door ? length - from_start : 1e9);
            colour = use_photos
                         ? photoColour((*photos)[static_cast<std::size_t>(wall) % photos->size()],
                                       column_hit->u, z, plan.height)
                         : wallColour(texture_seed, wall, column_hit->u, z);
            if (!use_photos) doorSurround(texture_seed, edge, z, colour);
          }
        }
      }
      if (d.z() < 0.0) {
        const double s_floor = -o.z() / d.z();
        if (s_floor < s) {
          s = s_floor;
          const Eigen::Vector3d p = o + s * d;
          colour = floorColour(texture_seed, p.x(), p.y());
        }
      } else if (d.z() > 0.0) {
        const double s_ceiling = (plan.height - o.z()) / d.z();
        if (s_ceiling < s) {
          s = s_ceiling;
          const Eigen::Vector3d p = o + s * d;
          colour = ceilingColour(texture_seed, p.x(), p.y());
        }
      }
      images.rgb.at<cv::Vec3b>(v, u) = colour;
      double measured = s;
      if (depth_model.noise > 0.0 && random != nullptr && std::isfinite(s)) {
        measured += depth_model.noise * s * s * random->gaussian();
      }
      const bool valid = std::isfinite(measured) && measured >= depth_model.min_depth &&
                         measured <= depth_model.max_depth;
      images.depth.at<std::uint16_t>(v, u) =
          valid ? static_cast<std::uint16_t>(std::lround(measured * 1000.0)) : std::uint16_t{0};
    }
  }
  return images;
}

}  // namespace engram::sim
