#include "engram/options_io.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <type_traits>
#include <utility>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "internal/line_reader.hpp"

namespace engram {
namespace {

// ---------------------------------------------------------------------------------------------
// Text helpers.

std::string_view trim(std::string_view text) {
  const std::string_view blanks = " \t\r\n";
  const std::size_t first = text.find_first_not_of(blanks);
  if (first == std::string_view::npos) return {};
  const std::size_t last = text.find_last_not_of(blanks);
  return text.substr(first, last - first + 1);
}

// The shortest %g text (15 to max_digits10 significant digits) that reads back as `value`.
std::string formatDouble(double value) {
  std::array<char, 64> buffer{};
  for (int precision = std::numeric_limits<double>::digits10;
       precision <= std::numeric_limits<double>::max_digits10; ++precision) {
    std::snprintf(buffer.data(), buffer.size(), "%.*g", precision, value);
    if (std::strtod(buffer.data(), nullptr) == value) break;
  }
  return buffer.data();
}

std::optional<double> parseDouble(std::string_view text) {
  const std::string copy(trim(text));
  if (copy.empty()) return std::nullopt;
  char* end = nullptr;
  const double value = std::strtod(copy.c_str(), &end);
  if (end != copy.c_str() + copy.size() || !std::isfinite(value)) return std::nullopt;
  return value;
}

std::optional<int> parseInteger(std::string_view text) {
  const std::string copy(trim(text));
  if (copy.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long long value = std::strtoll(copy.c_str(), &end, 10);
  if (end != copy.c_str() + copy.size() || errno == ERANGE) return std::nullopt;
  if (value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max()) {
    return std::nullopt;
  }
  return static_cast<int>(value);
}

// Splits at commas when there is one, else at blanks; every piece must be non-empty.
std::optional<std::vector<std::string_view>> splitList(std::string_view text) {
  text = trim(text);
  if (text.empty()) return std::nullopt;
  const bool by_comma = text.find(',') != std::string_view::npos;
  const std::string_view separators = by_comma ? std::string_view(",") : std::string_view(" \t");
  std::vector<std::string_view> pieces;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find_first_of(separators, start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view piece = trim(text.substr(start, end - start));
    if (!piece.empty()) {
      pieces.push_back(piece);
    } else if (by_comma) {
      return std::nullopt;  // "1,,2" or a trailing comma.
    }
    start = end + 1;
  }
  return pieces;
}

// ---------------------------------------------------------------------------------------------
// Codec<Value>: type name, formatting and parsing of one option type. The primary template
// serves the enums listed in EnumValues, through their toString() (found by ADL).

template <typename Enum>
struct EnumValues;

template <>
struct EnumValues<features::FeatureType> {
  static constexpr std::array kValues = {
      features::FeatureType::kOrb, features::FeatureType::kGfttOrb, features::FeatureType::kSift};
};

template <>
struct EnumValues<dictionary::NearestNeighborStrategy> {
  static constexpr std::array kValues = {dictionary::NearestNeighborStrategy::kKdTree,
                                         dictionary::NearestNeighborStrategy::kLsh,
                                         dictionary::NearestNeighborStrategy::kBruteForce};
};

template <>
struct EnumValues<loop::LikelihoodType> {
  static constexpr std::array kValues = {loop::LikelihoodType::kTfIdf,
                                         loop::LikelihoodType::kSimilarity};
};

template <>
struct EnumValues<registration::VisualEstimation> {
  static constexpr std::array kValues = {registration::VisualEstimation::k3dTo2d,
                                         registration::VisualEstimation::k3dTo3d};
};

template <>
struct EnumValues<graph::OptimizerStrategy> {
  static constexpr std::array kValues = {graph::OptimizerStrategy::kToro,
                                         graph::OptimizerStrategy::kGaussNewton,
                                         graph::OptimizerStrategy::kToroThenGaussNewton};
};

template <>
struct EnumValues<memory::TransferPolicy> {
  static constexpr std::array kValues = {memory::TransferPolicy::kPaper,
                                         memory::TransferPolicy::kTimeBudget};
};

template <>
struct EnumValues<graph::GaussNewtonOptions::Kernel> {
  static constexpr std::array kValues = {graph::GaussNewtonOptions::Kernel::kNone,
                                         graph::GaussNewtonOptions::Kernel::kCauchy};
};

template <typename Value>
struct Codec {
  static_assert(std::is_enum_v<Value>, "no Codec for this option type");
  static std::string type() {
    std::string names;
    for (const Value value : EnumValues<Value>::kValues) {
      if (!names.empty()) names += '|';
      names += toString(value);
    }
    return names;
  }
  static std::string format(Value value) { return std::string(toString(value)); }
  static std::optional<Value> parse(std::string_view text) {
    text = trim(text);
    for (const Value value : EnumValues<Value>::kValues) {
      if (toString(value) == text) return value;
    }
    return std::nullopt;
  }
};

template <>
struct Codec<int> {
  static std::string type() { return "integer"; }
  static std::string format(int value) { return std::to_string(value); }
  static std::optional<int> parse(std::string_view text) { return parseInteger(text); }
};

template <>
struct Codec<double> {
  static std::string type() { return "number"; }
  static std::string format(double value) { return formatDouble(value); }
  static std::optional<double> parse(std::string_view text) { return parseDouble(text); }
};

template <>
struct Codec<std::string> {
  static std::string type() { return "text"; }
  static std::string format(const std::string& value) { return value; }
  static std::optional<std::string> parse(std::string_view text) { return std::string(trim(text)); }
};

template <>
struct Codec<bool> {
  static std::string type() { return "true|false"; }
  static std::string format(bool value) { return value ? "true" : "false"; }
  static std::optional<bool> parse(std::string_view text) {
    text = trim(text);
    if (text == "true") return true;
    if (text == "false") return false;
    return std::nullopt;
  }
};

template <>
struct Codec<std::vector<double>> {
  static std::string type() { return "list of numbers (comma- or space-separated)"; }
  static std::string format(const std::vector<double>& values) {
    std::string text;
    for (const double value : values) {
      if (!text.empty()) text += ',';
      text += formatDouble(value);
    }
    return text;
  }
  static std::optional<std::vector<double>> parse(std::string_view text) {
    const std::optional<std::vector<std::string_view>> pieces = splitList(text);
    if (!pieces) return std::nullopt;
    std::vector<double> values;
    for (const std::string_view piece : *pieces) {
      const std::optional<double> value = parseDouble(piece);
      if (!value) return std::nullopt;
      values.push_back(*value);
    }
    return values;
  }
};

// ---------------------------------------------------------------------------------------------
// The option table.

struct OptionEntry {
  std::string section;
  std::string field;
  std::string key;
  std::string command_line_name;
  std::string type;
  std::string default_value;
  std::string description;
  std::function<std::string(const RtabmapOptions&)> get;
  /// Parses and assigns; false (and `options` unchanged) when the text does not parse.
  std::function<bool(RtabmapOptions&, std::string_view)> set;
};

// One option whose value `access` reaches inside RtabmapOptions (a field of a section, or of a
// struct nested in one); `access` is generic, so it reads a const and writes a mutable struct.
template <typename Value, typename Access>
OptionEntry makeEntryWith(const char* section, const char* field, Access access,
                          const char* default_value, const char* description) {
  OptionEntry entry;
  entry.section = section;
  entry.field = field;
  entry.key = std::string(section) + "." + field;
  entry.type = Codec<Value>::type();
  entry.default_value = default_value;
  entry.description = description;
  entry.get = [access](const RtabmapOptions& options) {
    return Codec<Value>::format(access(options));
  };
  entry.set = [access](RtabmapOptions& options, std::string_view text) {
    std::optional<Value> value = Codec<Value>::parse(text);
    if (!value) return false;
    access(options) = std::move(*value);
    return true;
  };
  return entry;
}

template <typename Section, typename Value>
OptionEntry makeEntry(const char* section, Section RtabmapOptions::*section_member,
                      const char* field, Value Section::*field_member, const char* default_value,
                      const char* description) {
  const auto access = [ section_member, field_member ](auto& options) -> auto& {
    return (options.*section_member).*field_member;
  };
  return makeEntryWith<Value>(section, field, access, default_value, description);
}

// An option of a struct nested in a section (storage.sqlite.image_format is
// "storage.image_format").
template <typename Section, typename Nested, typename Value>
OptionEntry makeNestedEntry(const char* section, Section RtabmapOptions::*section_member,
                            Nested Section::*nested_member, const char* field,
                            Value Nested::*field_member, const char* default_value,
                            const char* description) {
  const auto access = [ section_member, nested_member, field_member ](auto& options) -> auto& {
    return (options.*section_member).*nested_member.*field_member;
  };
  return makeEntryWith<Value>(section, field, access, default_value, description);
}

// Names the field once, so that keys always spell the struct members.
#define ENGRAM_OPTION(section, field, default_value, description)                                  \
  makeEntry(#section, &RtabmapOptions::section, #field, &decltype(RtabmapOptions::section)::field, \
            default_value, description)

std::vector<OptionEntry> featureAndDictionaryEntries() {
  return {
      ENGRAM_OPTION(features, type, "gftt_orb",
                    "Detector/descriptor: ORB, GFTT corners + ORB (the reference's), or SIFT"),
      ENGRAM_OPTION(features, max_features, "400",
                    "Keypoints kept per image, strongest first (> 0)"),
      ENGRAM_OPTION(features, image_scale, "1",
                    "Images are resized by this factor before detection, (0, 1]"),
      ENGRAM_OPTION(features, gftt_quality_level, "0.001",
                    "GFTT: minimal corner quality relative to the best corner, (0, 1)"),
      ENGRAM_OPTION(features, gftt_min_distance, "7",
                    "GFTT: minimal distance between corners, pixels (>= 0)"),
      ENGRAM_OPTION(features, orb_levels, "8", "ORB: pyramid levels (>= 1)"),
      ENGRAM_OPTION(features, orb_scale_factor, "1.2",
                    "ORB: scale factor between pyramid levels (> 1)"),
      ENGRAM_OPTION(features, orb_fast_threshold, "20",
                    "ORB: FAST threshold of the orb detector (> 0)"),
      ENGRAM_OPTION(features, sift_contrast_threshold, "0.04", "SIFT: contrast threshold (> 0)"),
      ENGRAM_OPTION(features, min_depth, "0", "Depth below this gives no 3D point, metres (>= 0)"),
      ENGRAM_OPTION(features, max_depth, "0",
                    "Depth above this gives no 3D point, metres (>= 0; 0 = no limit)"),
      ENGRAM_OPTION(dictionary, nndr_ratio, "0.8",
                    "Nearest-neighbour distance ratio: a descriptor joins its nearest word when "
                    "d1 <= ratio * d2, (0, 1]"),
      ENGRAM_OPTION(dictionary, strategy, "kdtree",
                    "Nearest-word search: seeded randomized kd-trees, FLANN multi-probe LSH "
                    "(binary only), exhaustive"),
      ENGRAM_OPTION(dictionary, kdtree_trees, "4", "kd-tree: randomized trees (>= 1)"),
      ENGRAM_OPTION(dictionary, kdtree_checks, "32",
                    "kd-tree: float descriptors checked per query (> 0, or 0: exhaustive)"),
      ENGRAM_OPTION(dictionary, kdtree_checks_binary, "128",
                    "kd-tree: binary descriptors checked per query (> 0, or 0: exhaustive)"),
      ENGRAM_OPTION(dictionary, lsh_tables, "12", "LSH: hash tables (>= 1)"),
      ENGRAM_OPTION(dictionary, lsh_key_bits, "20", "LSH: key bits (1..32)"),
      ENGRAM_OPTION(dictionary, lsh_multi_probe_level, "2", "LSH: multi-probe level (>= 0)"),
      ENGRAM_OPTION(dictionary, rebuild_factor, "2",
                    "The search index is rebuilt when it has grown to this factor of its size at "
                    "the last build (> 1)"),
  };
}

std::vector<OptionEntry> memoryAndLoopEntries() {
  return {
      ENGRAM_OPTION(memory, stm_size, "10",
                    "S: nodes kept in short-term memory, never loop-closure candidates (> 0)"),
      ENGRAM_OPTION(memory, rehearsal_similarity, "0.45",
                    "Y: rehearsal similarity threshold, [0, 1]; above 1 disables rehearsal"),
      ENGRAM_OPTION(memory, rehearsal_max_translation, "0.1",
                    "Rehearsal merges only when every |dx|, |dy|, |dz| <= this, metres (>= 0)"),
      ENGRAM_OPTION(
          memory, rehearsal_max_rotation, "0.1",
          "Rehearsal merges only when every |droll|, |dpitch|, |dyaw| <= this, radians (>= 0)"),
      ENGRAM_OPTION(memory, bad_signature_ratio, "0.25",
                    "A node with fewer words than this fraction of max_features is bad (no "
                    "loop-closure detection), [0, 1]"),
      ENGRAM_OPTION(memory, time_limit_ms, "0",
                    "T: after a frame that took longer than this (ms), nodes move from WM to LTM "
                    "(>= 0; 0 = off; the paper's experiments use 700)"),
      ENGRAM_OPTION(memory, transfer_policy, "paper",
                    "How many nodes move to LTM under T: paper ((added + retrieved) + 1 after a "
                    "frame over T) or time_budget (also WM down to the size that fits T by the "
                    "frames measured: a fixed part plus a cost per WM node)"),
      ENGRAM_OPTION(memory, working_memory_budget, "0",
                    "After any frame, nodes move from WM to LTM until WM holds at most this many "
                    "(>= 0; 0 = no budget)"),
      ENGRAM_OPTION(memory, max_retrieved, "2",
                    "Retrieval: LTM nodes brought back to WM per frame around the highest "
                    "hypothesis (>= 0; 0 = none)"),
      ENGRAM_OPTION(memory, retrieval_max_depth, "17",
                    "Retrieval: graph depth searched breadth-first around the hypothesis (>= 1)"),
      ENGRAM_OPTION(memory, recent_wm_ratio, "0.2",
                    "WM nodes newer than the last loop-closure node are not transferred while "
                    "they are fewer than this fraction of WM, [0, 1]"),
      ENGRAM_OPTION(memory, keep_one_node_per_session, "true",
                    "Never transfer the last WM node of a session (the paper's proposal)"),
      ENGRAM_OPTION(bayes, prediction_coefficients,
                    "0.1,0.36,0.3,0.16,0.062,0.0151,0.00255,0.000324,2.5e-05,1.3e-06,4.8e-08,"
                    "1.2e-09,1.9e-11,2.2e-13,1.7e-15,8.5e-18,2.9e-20,6.9e-23",
                    "Transition coefficients: P(vp | place), P(self | place), then P(neighbour at "
                    "graph depth d | place) for d = 1, 2, ... (>= 2 values, all >= 0)"),
      ENGRAM_OPTION(
          bayes, virtual_place_prior, "0.9",
          "P(vp | vp): mass the virtual place keeps, the rest spread over the places, (0, 1)"),
      ENGRAM_OPTION(bayes, max_column_size, "132",
                    "A place's prediction column holds at most this many nodes, the shallowest "
                    "(>= 0; 0 = no bound): the posterior's cost per WM node stays constant "
                    "where loop closures join many passes through a place"),
      ENGRAM_OPTION(loop, likelihood, "tf_idf",
                    "Raw likelihood: TF-IDF score (the reference's) or the rehearsal similarity"),
      ENGRAM_OPTION(
          loop, loop_threshold, "0.11",
          "H: a loop closure is accepted when the hypothesis value 1 - p(vp) >= H, [0, 1]"),
      ENGRAM_OPTION(loop, loop_ratio, "0",
                    "Ratio test: the value must also be >= loop_ratio * the previous frame's "
                    "value, [0, 1] (0 = off)"),
  };
}

std::vector<OptionEntry> registrationEntries() {
  using registration::CorrelativeOptions;
  using registration::IcpOptions;
  using registration::RegistrationOptions;
  using registration::VisualRegistrationOptions;
  const auto visual = [](const char* field, auto member, const char* default_value,
                         const char* description) {
    return makeNestedEntry("registration", &RtabmapOptions::registration,
                           &RegistrationOptions::visual, field, member, default_value, description);
  };
  const auto icp = [](const char* field, auto member, const char* default_value,
                      const char* description) {
    return makeNestedEntry("registration", &RtabmapOptions::registration, &RegistrationOptions::icp,
                           field, member, default_value, description);
  };
  const auto search = [](const char* field, auto member, const char* default_value,
                         const char* description) {
    return makeNestedEntry("registration", &RtabmapOptions::registration,
                           &RegistrationOptions::correlative, field, member, default_value,
                           description);
  };
  return {
      ENGRAM_OPTION(
          registration, planar, "false",
          "The robot moves on a plane: loop closures are 3 DoF (x, y, yaw), refined by 2D "
          "ICP when both nodes have laser scans"),
      ENGRAM_OPTION(
          registration, icp_refinement, "true",
          "With planar, refine the visual transform by 2D ICP when both nodes have scans"),
      visual("estimation", &VisualRegistrationOptions::estimation, "3d_to_2d",
             "Visual transform: PnP on the pixels of one node (3d_to_2d) or rigid fit of both "
             "nodes' 3D points (3d_to_3d, the paper's)"),
      visual("inlier_distance", &VisualRegistrationOptions::inlier_distance, "0.1",
             "3d_to_3d: inlier distance, metres (> 0)"),
      visual("reprojection_error", &VisualRegistrationOptions::reprojection_error, "2",
             "3d_to_2d: inlier reprojection error, pixels (> 0)"),
      visual("ransac_iterations", &VisualRegistrationOptions::iterations, "1000",
             "RANSAC samples at most (>= 1); fewer when the confidence is reached"),
      visual("ransac_confidence", &VisualRegistrationOptions::confidence, "0.99",
             "RANSAC stops when an all-inlier sample has been drawn with this probability, (0, 1)"),
      visual("min_inliers", &VisualRegistrationOptions::min_inliers, "5",
             "I: a visual transform is accepted with at least this many inliers (>= 3)"),
      visual("refine_iterations", &VisualRegistrationOptions::refine_iterations, "5",
             "Refits on the inliers of the previous fit, at most (>= 0)"),
      icp("icp_max_correspondence_distance", &IcpOptions::max_correspondence_distance, "0.1",
          "ICP: pairs farther apart are not matched, metres (> 0)"),
      icp("icp_max_iterations", &IcpOptions::max_iterations, "30",
          "ICP: iterations at most (>= 1)"),
      icp("icp_convergence_translation", &IcpOptions::convergence_translation, "0.001",
          "ICP: converged when an iteration moves less than this, metres (>= 0) ..."),
      icp("icp_convergence_rotation", &IcpOptions::convergence_rotation, "0.001",
          "ICP: ... and turns less than this, radians (>= 0)"),
      icp("icp_trim_ratio", &IcpOptions::trim_ratio, "0.85",
          "ICP: at most this fraction of the scan's points is matched, smallest residuals first "
          "(trimmed ICP), (0, 1]"),
      icp("icp_normal_neighbors", &IcpOptions::normal_neighbors, "5",
          "ICP point-to-line: points the normal is fitted to (>= 2)"),
      icp("icp_max_translation_correction", &IcpOptions::max_translation_correction, "0.2",
          "ICP: rejected when the result moved farther from the guess, metres (> 0)"),
      icp("icp_max_rotation_correction", &IcpOptions::max_rotation_correction, "0.78",
          "ICP: rejected when the result turned more from the guess, radians (> 0)"),
      icp("icp_min_correspondence_ratio", &IcpOptions::min_correspondence_ratio, "0.1",
          "ICP: rejected when fewer than this fraction of the points match at the result, [0, 1]"),
      search("search_resolution", &CorrelativeOptions::resolution, "0.05",
             "Scan search before ICP (odometry refinement, proximity): grid cell and "
             "translation step, metres (> 0)"),
      search("search_linear_window", &CorrelativeOptions::linear_window, "0.5",
             "Scan search: translations within +- this of the guess, metres (>= 0)"),
      search("search_angular_window", &CorrelativeOptions::angular_window, "0.35",
             "Scan search: rotations within +- this of the guess, radians (>= 0)"),
      search("search_max_range", &CorrelativeOptions::max_range, "30",
             "Scan search: points farther than this are left out of it, metres (> 0)"),
      search("search_coarse_factor", &CorrelativeOptions::coarse_factor, "8",
             "Scan search: cells per side of its low-resolution bound (>= 1)"),
  };
}

std::vector<OptionEntry> storageEntries() {
  using storage::SqliteStorageOptions;
  using storage::StorageOptions;
  return {
      ENGRAM_OPTION(storage, database_path, "",
                    "SQLite database of the map, created or resumed; empty = LTM in RAM only"),
      ENGRAM_OPTION(storage, async_writes, "false",
                    "Write each frame's batch on a background thread, done before the next read"),
      makeNestedEntry("storage", &RtabmapOptions::storage, &StorageOptions::sqlite, "image_format",
                      &SqliteStorageOptions::image_format, ".jpg",
                      "Encoding of stored images: .jpg (lossy) or .png (lossless); depth is "
                      "always lossless"),
      makeNestedEntry("storage", &RtabmapOptions::storage, &StorageOptions::sqlite, "jpeg_quality",
                      &SqliteStorageOptions::jpeg_quality, "90", "JPEG quality, [1, 100]"),
      makeNestedEntry("storage", &RtabmapOptions::storage, &StorageOptions::sqlite,
                      "verify_on_open", &SqliteStorageOptions::verify_on_open, "true",
                      "Check an existing database's integrity when opening it (O(file size))"),
  };
}

std::vector<OptionEntry> graphEntries() {
  using graph::GaussNewtonOptions;
  using graph::OptimizerOptions;
  using graph::ToroOptions;
  const auto toro = [](const char* field, auto member, const char* default_value,
                       const char* description) {
    return makeNestedEntry("graph", &RtabmapOptions::graph, &OptimizerOptions::toro, field, member,
                           default_value, description);
  };
  const auto gn = [](const char* field, auto member, const char* default_value,
                     const char* description) {
    return makeNestedEntry("graph", &RtabmapOptions::graph, &OptimizerOptions::gauss_newton, field,
                           member, default_value, description);
  };
  return {
      // "optimizer", not the member's name: --strategy is the dictionary's.
      makeEntry("graph", &RtabmapOptions::graph, "optimizer", &OptimizerOptions::strategy,
                "toro+gn",
                "Pose-graph optimizer: TORO (toro), Levenberg-Marquardt (gn), or TORO then "
                "Levenberg-Marquardt (toro+gn)"),
      ENGRAM_OPTION(graph, rejection_sigmas, "3",
                    "A new link whose error after optimisation exceeds this many standard "
                    "deviations is rejected (>= 0; 0 = off)"),
      toro("toro_iterations", &ToroOptions::iterations, "100",
           "TORO passes at most, strategy toro (>= 1)"),
      toro("toro_epsilon", &ToroOptions::epsilon, "1e-05",
           "TORO stops when a pass changes chi2 by less than this fraction (>= 0)"),
      ENGRAM_OPTION(graph, toro_iterations_before_refinement, "10",
                    "TORO passes before Levenberg-Marquardt in toro+gn (>= 1)"),
      gn("gn_max_iterations", &GaussNewtonOptions::max_iterations, "1000",
         "Levenberg-Marquardt iterations at most (>= 1)"),
      gn("gn_relative_decrease", &GaussNewtonOptions::relative_decrease, "1e-09",
         "Levenberg-Marquardt stops when a step lowers chi2 by less than this fraction (>= 0)"),
      gn("gn_initial_lambda", &GaussNewtonOptions::initial_lambda, "0.0001",
         "Levenberg-Marquardt's first damping, relative to each variable's curvature (> 0)"),
      gn("kernel", &GaussNewtonOptions::kernel, "none",
         "Robust kernel of the refinement: none or cauchy"),
      gn("kernel_width", &GaussNewtonOptions::kernel_width, "3",
         "The kernel's width, in standard deviations (> 0)"),
  };
}

std::vector<OptionEntry> localMapEntries() {
  return {
      ENGRAM_OPTION(local_map, join_min_loop_closures, "3",
                    "A part of the graph not joined to the local map (another session) joins it "
                    "with this many mutually consistent loop closures (>= 1; 1 = on the first, "
                    "as the paper)"),
      ENGRAM_OPTION(local_map, proximity_loop_closures, "false",
                    "After each frame, register its laser scan by 2D ICP against the nearest "
                    "node of another pass through the neighbourhood (laser-only loop closures)"),
      ENGRAM_OPTION(local_map, proximity_radius, "10",
                    "Proximity candidates lie within this distance of the new node, metres (> 0)"),
      ENGRAM_OPTION(local_map, proximity_max_angle, "0.7853981633974483",
                    "... and within this heading difference, radians (> 0; pi/4)"),
      ENGRAM_OPTION(local_map, proximity_max_candidates, "1",
                    "Proximity registrations per frame, nearest pass first (>= 1)"),
      ENGRAM_OPTION(local_map, scan_loop_closures, "false",
                    "Search each new node's scan by branch and bound over the submaps of a WM "
                    "node of its map and of another map (loops beyond proximity, joins)"),
      ENGRAM_OPTION(local_map, scan_loop_window_per_metre, "0.1",
                    "... within a window growing by this per metre of path (m and rad, > 0)"),
      ENGRAM_OPTION(local_map, scan_loop_max_window, "5",
                    "... up to this, metres (> 0; another map's: this, every heading)"),
      ENGRAM_OPTION(local_map, scan_loop_min_score, "0.6",
                    "... accepting a match that explains this share of the scan ((0, 1])"),
      ENGRAM_OPTION(local_map, icp_odometry_refinement, "false",
                    "Refine each neighbour link by the registration of the two nodes' "
                    "scans, started from it (kept when ICP fails)"),
      ENGRAM_OPTION(local_map, icp_odometry_gate, "16.27",
                    "... kept also when the registration and the odometry differ by a squared "
                    "Mahalanobis distance above this (> 0)"),
  };
}

#undef ENGRAM_OPTION

// "--" + field with '_' -> '-', or "--section-field" when another section has the same field.
void assignCommandLineNames(std::vector<OptionEntry>& entries) {
  std::map<std::string, int> field_uses;
  for (const OptionEntry& entry : entries) ++field_uses[entry.field];
  for (OptionEntry& entry : entries) {
    std::string name =
        field_uses[entry.field] > 1 ? entry.section + "_" + entry.field : entry.field;
    for (char& character : name) {
      if (character == '_') character = '-';
    }
    entry.command_line_name = "--" + name;
  }
}

const std::vector<OptionEntry>& optionTable() {
  static const std::vector<OptionEntry> table = [] {
    std::vector<OptionEntry> entries = featureAndDictionaryEntries();
    for (OptionEntry& entry : memoryAndLoopEntries()) entries.push_back(std::move(entry));
    for (OptionEntry& entry : registrationEntries()) entries.push_back(std::move(entry));
    for (OptionEntry& entry : storageEntries()) entries.push_back(std::move(entry));
    for (OptionEntry& entry : graphEntries()) entries.push_back(std::move(entry));
    for (OptionEntry& entry : localMapEntries()) entries.push_back(std::move(entry));
    assignCommandLineNames(entries);
    return entries;
  }();
  return table;
}

// Deprecated and RTAB-Map-style keys -> our keys.
constexpr std::array<std::pair<std::string_view, std::string_view>, 22> kRenamedKeys = {{
    {"Mem/STMSize", "memory.stm_size"},
    {"Rtabmap/TimeThr", "memory.time_limit_ms"},
    {"Rtabmap/MemoryThr", "memory.working_memory_budget"},
    {"Rtabmap/MaxRetrieved", "memory.max_retrieved"},
    {"Mem/RecentWmRatio", "memory.recent_wm_ratio"},
    {"Mem/RehearsalSimilarity", "memory.rehearsal_similarity"},
    {"Kp/BadSignRatio", "memory.bad_signature_ratio"},
    {"Kp/MaxFeatures", "features.max_features"},
    {"Kp/NndrRatio", "dictionary.nndr_ratio"},
    {"Rtabmap/LoopThr", "loop.loop_threshold"},
    {"Rtabmap/LoopRatio", "loop.loop_ratio"},
    {"Vis/MinInliers", "registration.min_inliers"},
    {"Vis/InlierDistance", "registration.inlier_distance"},
    {"Vis/PnPReprojError", "registration.reprojection_error"},
    {"Vis/Iterations", "registration.ransac_iterations"},
    {"Reg/Force3DoF", "registration.planar"},
    {"Icp/MaxCorrespondenceDistance", "registration.icp_max_correspondence_distance"},
    {"Icp/Iterations", "registration.icp_max_iterations"},
    {"Icp/MaxTranslation", "registration.icp_max_translation_correction"},
    {"Icp/MaxRotation", "registration.icp_max_rotation_correction"},
    {"Optimizer/Epsilon", "graph.toro_epsilon"},
    {"RGBD/OptimizeMaxError", "graph.rejection_sigmas"},
}};

const OptionEntry* findEntry(std::string_view name) {
  for (const auto& [old_key, new_key] : kRenamedKeys) {
    if (name == old_key) {
      name = new_key;
      break;
    }
  }
  const std::string_view without_dashes =
      name.substr(std::min(name.find_first_not_of('-'), name.size()));
  for (const OptionEntry& entry : optionTable()) {
    if (name == entry.key) return &entry;
    if (without_dashes == std::string_view(entry.command_line_name).substr(2)) return &entry;
  }
  return nullptr;
}

bool isSection(std::string_view name) {
  for (const OptionEntry& entry : optionTable()) {
    if (entry.section == name) return true;
  }
  return false;
}

// One INI statement; `section` is the current [section] ("" before the first header).
void applyIniLine(std::string_view line, const std::string& path, std::size_t line_number,
                  std::string& section, RtabmapOptions& options) {
  line = trim(line.substr(0, line.find_first_of("#;")));
  if (line.empty()) return;
  if (line.front() == '[') {
    if (line.back() != ']') throw ParseError(path, line_number, "'[' without a closing ']'");
    const std::string name(trim(line.substr(1, line.size() - 2)));
    if (!isSection(name)) {
      throw ParseError(path, line_number,
                       "unknown section [" + name +
                           "] (expected features, dictionary, memory, bayes, loop, registration, "
                           "storage or graph)");
    }
    section = name;
    return;
  }
  const std::size_t equals = line.find('=');
  if (equals == std::string_view::npos) {
    throw ParseError(path, line_number,
                     "expected 'name = value' or '[section]', found '" + std::string(line) + "'");
  }
  const std::string_view name = trim(line.substr(0, equals));
  if (name.empty()) throw ParseError(path, line_number, "missing option name before '='");
  const bool qualified = name.find_first_of("./") != std::string_view::npos;
  const std::string key =
      section.empty() || qualified ? std::string(name) : section + "." + std::string(name);
  try {
    setOption(options, key, trim(line.substr(equals + 1)));
  } catch (const InvalidOptionsError& error) {
    throw ParseError(path, line_number, error.what());
  }
}

OptionInfo describe(const OptionEntry& entry, const RtabmapOptions& options) {
  return OptionInfo{entry.key,  entry.command_line_name, entry.get(options), entry.description,
                    entry.type, entry.default_value};
}

}  // namespace

std::vector<OptionInfo> describeOptions(const RtabmapOptions& options) {
  std::vector<OptionInfo> infos;
  for (const OptionEntry& entry : optionTable()) infos.push_back(describe(entry, options));
  return infos;
}

std::optional<OptionInfo> findOption(std::string_view name, const RtabmapOptions& options) {
  const OptionEntry* entry = findEntry(trim(name));
  if (entry == nullptr) return std::nullopt;
  return describe(*entry, options);
}

void setOption(RtabmapOptions& options, std::string_view key, std::string_view value) {
  const OptionEntry* entry = findEntry(trim(key));
  if (entry == nullptr) {
    throw InvalidOptionsError("unknown option '" + std::string(key) + "' (value '" +
                              std::string(value) + "')");
  }
  if (!entry->set(options, value)) {
    const std::string alias =
        entry->key == key ? std::string() : " (given as '" + std::string(key) + "')";
    throw InvalidOptionsError("option " + entry->key + alias + ": invalid value '" +
                              std::string(value) + "', expected " + entry->type);
  }
}

RtabmapOptions readOptionsIni(const std::string& path, RtabmapOptions base) {
  io::LineReader reader(path);
  std::string section;
  for (std::string line; reader.next(line);) {
    applyIniLine(line, path, reader.lineNumber(), section, base);
  }
  if (std::optional<std::string> error = base.validate()) {
    throw InvalidOptionsError(path + ": " + *error);
  }
  return base;
}

void writeOptionsIni(const RtabmapOptions& options, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw IoError(path, "cannot open for writing");
  out << formatOptions(options);
  out.flush();
  if (!out) throw IoError(path, "write failed");
}

std::string formatOptions(const RtabmapOptions& options) {
  std::ostringstream text;
  text << "# Engram options (engram::RtabmapOptions). Read back with engram::readOptionsIni or\n"
          "# engram-lcd --config FILE; each option can also be given as --name VALUE.\n";
  std::string section;
  for (const OptionEntry& entry : optionTable()) {
    if (entry.section != section) {
      section = entry.section;
      text << "\n[" << section << "]\n";
    }
    text << "# " << entry.description << "\n#   " << entry.command_line_name << " (" << entry.type
         << ", default " << entry.default_value << ")\n"
         << entry.field << " = " << entry.get(options) << '\n';
  }
  return text.str();
}

}  // namespace engram
