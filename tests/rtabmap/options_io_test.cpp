#include "engram/options_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "engram/core/errors.hpp"
#include "test_data.hpp"

namespace engram {
namespace {

std::map<std::string, std::string> valuesByKey(const RtabmapOptions& options) {
  std::map<std::string, std::string> values;
  for (const OptionInfo& info : describeOptions(options)) values[info.key] = info.value;
  return values;
}

std::string valueOf(const RtabmapOptions& options, const std::string& key) {
  return valuesByKey(options).at(key);
}

/// Valid options where every field differs from its default, with doubles that need all 17
/// digits to round-trip.
RtabmapOptions everyFieldChanged() {
  RtabmapOptions options;
  options.features.type = features::FeatureType::kSift;
  options.features.max_features = 123;
  options.features.image_scale = 1.0 / 3.0;
  options.features.gftt_quality_level = 0.1 + 0.2;
  options.features.gftt_min_distance = 2.5;
  options.features.orb_levels = 3;
  options.features.orb_scale_factor = 1.0 + 1e-15;
  options.features.orb_fast_threshold = 7;
  options.features.sift_contrast_threshold = 0.012345678901234568;
  options.features.min_depth = 0.3;
  options.features.max_depth = 12.75;
  options.dictionary.nndr_ratio = std::sqrt(0.5);
  options.dictionary.strategy = dictionary::NearestNeighborStrategy::kBruteForce;
  options.dictionary.kdtree_trees = 2;
  options.dictionary.kdtree_checks = 0;
  options.dictionary.kdtree_checks_binary = 256;
  options.dictionary.lsh_tables = 3;
  options.dictionary.lsh_key_bits = 16;
  options.dictionary.lsh_multi_probe_level = 0;
  options.dictionary.rebuild_factor = 1.5;
  options.memory.stm_size = 3;
  options.memory.rehearsal_similarity = std::nextafter(0.45, 1.0);
  options.memory.rehearsal_max_translation = 1e-300;
  options.memory.rehearsal_max_rotation = 0.4487989505128276;  // pi / 7
  options.memory.bad_signature_ratio = 0.0;
  options.memory.time_limit_ms = 700.0;
  options.memory.working_memory_budget = 500;
  options.memory.max_retrieved = 5;
  options.memory.retrieval_max_depth = 3;
  options.memory.recent_wm_ratio = 0.125;
  options.memory.keep_one_node_per_session = false;
  options.memory.transfer_policy = memory::TransferPolicy::kTimeBudget;
  options.storage.database_path = "/tmp/a map with spaces.db";
  options.storage.async_writes = true;
  options.storage.sqlite.image_format = ".png";
  options.storage.sqlite.jpeg_quality = 75;
  options.storage.sqlite.verify_on_open = false;
  options.graph.strategy = graph::OptimizerStrategy::kToro;
  options.graph.rejection_sigmas = 2.5;
  options.local_map.join_min_loop_closures = 5;
  options.local_map.proximity_loop_closures = true;
  options.local_map.proximity_radius = 7.5;
  options.local_map.proximity_max_angle = 0.5;
  options.local_map.proximity_max_candidates = 2;
  options.local_map.scan_loop_closures = true;
  options.local_map.scan_loop_window_per_metre = 0.05;
  options.local_map.scan_loop_max_window = 3.0;
  options.local_map.scan_loop_min_score = 0.7;
  options.local_map.icp_odometry_refinement = true;
  options.local_map.icp_odometry_gate = 11.34;
  options.registration.correlative.resolution = 0.03;
  options.registration.correlative.linear_window = 0.8;
  options.registration.correlative.angular_window = 0.2;
  options.registration.correlative.max_range = 20.0;
  options.registration.correlative.coarse_factor = 4;
  options.graph.toro.iterations = 50;
  options.graph.toro.epsilon = 1e-4;
  options.graph.toro_iterations_before_refinement = 5;
  options.graph.gauss_newton.max_iterations = 20;
  options.graph.gauss_newton.relative_decrease = 1e-6;
  options.graph.gauss_newton.initial_lambda = 1e-3;
  options.graph.gauss_newton.kernel = graph::GaussNewtonOptions::Kernel::kCauchy;
  options.graph.gauss_newton.kernel_width = 2.0;
  options.registration.planar = true;
  options.registration.icp_refinement = false;
  options.registration.visual.estimation = registration::VisualEstimation::k3dTo3d;
  options.registration.visual.inlier_distance = 0.05;
  options.registration.visual.reprojection_error = 3.5;
  options.registration.visual.iterations = 200;
  options.registration.visual.confidence = 0.995;
  options.registration.visual.min_inliers = 20;
  options.registration.visual.refine_iterations = 2;
  options.registration.icp.max_correspondence_distance = 0.3;
  options.registration.icp.max_iterations = 50;
  options.registration.icp.convergence_translation = 1e-5;
  options.registration.icp.convergence_rotation = 2e-5;
  options.registration.icp.trim_ratio = 0.9;
  options.registration.icp.normal_neighbors = 7;
  options.registration.icp.max_translation_correction = 0.5;
  options.registration.icp.max_rotation_correction = 0.3;
  options.registration.icp.min_correspondence_ratio = 0.25;
  options.bayes.prediction_coefficients = {0.2, 0.5, 1.0 / 3.0};
  options.bayes.virtual_place_prior = 0.85;
  options.bayes.max_column_size = 40;
  options.loop.likelihood = loop::LikelihoodType::kSimilarity;
  options.loop.loop_threshold = 0.123456789;
  options.loop.loop_ratio = 0.9;
  return options;
}

/// Writes `text` to `name` in `folder` and returns the path.
std::string writeFile(const testing::TemporaryDirectory& folder, const std::string& name,
                      const std::string& text) {
  std::string path = folder.file(name);
  std::ofstream(path) << text;
  return path;
}

TEST(OptionsIo, DefaultsAreValid) {
  EXPECT_EQ(RtabmapOptions{}.validate(), std::nullopt);
  for (const OptionInfo& info : describeOptions()) {
    EXPECT_EQ(info.value, info.default_value)
        << info.key << ": documented default differs from RtabmapOptions{}";
  }
}

TEST(OptionsIo, TableCoversEverySectionWithSectionDotFieldKeys) {
  std::set<std::string> sections;
  for (const OptionInfo& info : describeOptions()) {
    const std::size_t dot = info.key.find('.');
    ASSERT_NE(dot, std::string::npos) << info.key;
    sections.insert(info.key.substr(0, dot));
    EXPECT_FALSE(info.description.empty()) << info.key;
    EXPECT_FALSE(info.type.empty()) << info.key;
  }
  EXPECT_EQ(sections, (std::set<std::string>{"features", "dictionary", "memory", "bayes", "loop",
                                             "registration", "storage", "graph", "local_map"}));
  EXPECT_EQ(describeOptions().size(), 87U);
}

TEST(OptionsIo, EveryCommandLineNameIsUnique) {
  std::set<std::string> names;
  for (const OptionInfo& info : describeOptions()) {
    EXPECT_EQ(info.command_line_name.rfind("--", 0), 0U) << info.command_line_name;
    EXPECT_EQ(info.command_line_name.find('_'), std::string::npos) << info.command_line_name;
    EXPECT_TRUE(names.insert(info.command_line_name).second)
        << "duplicate " << info.command_line_name;
  }
  for (const char* expected : {"--stm-size", "--loop-threshold", "--max-features", "--nndr-ratio",
                               "--rehearsal-similarity"}) {
    EXPECT_EQ(names.count(expected), 1U) << expected;
  }
}

TEST(OptionsIo, EveryOptionRoundTripsThroughSetOption) {
  const std::map<std::string, std::string> defaults = valuesByKey(RtabmapOptions{});
  const std::map<std::string, std::string> changed = valuesByKey(everyFieldChanged());
  for (const OptionInfo& info : describeOptions()) {
    ASSERT_NE(changed.at(info.key), defaults.at(info.key)) << info.key << " is not exercised";
    RtabmapOptions options;
    setOption(options, info.key, changed.at(info.key));
    std::map<std::string, std::string> expected = defaults;
    expected[info.key] = changed.at(info.key);
    EXPECT_EQ(valuesByKey(options), expected) << "setting " << info.key;
    setOption(options, info.command_line_name.substr(2), info.default_value);
    EXPECT_EQ(valuesByKey(options), defaults) << "resetting " << info.command_line_name;
  }
}

TEST(OptionsIo, SetOptionAcceptsCommandLineNamesWithOrWithoutDashes) {
  RtabmapOptions options;
  setOption(options, "stm-size", "25");
  setOption(options, "--loop-threshold", "0.2");
  setOption(options, "type", "orb");
  EXPECT_EQ(options.memory.stm_size, 25);
  EXPECT_EQ(options.loop.loop_threshold, 0.2);
  EXPECT_EQ(options.features.type, features::FeatureType::kOrb);
}

TEST(OptionsIo, FindOptionAcceptsEveryNameOfAnOption) {
  RtabmapOptions options;
  options.memory.stm_size = 42;
  for (const char* name : {"memory.stm_size", "stm-size", "--stm-size", "Mem/STMSize"}) {
    const std::optional<OptionInfo> info = findOption(name, options);
    ASSERT_TRUE(info.has_value()) << name;
    EXPECT_EQ(info->key, "memory.stm_size");
    EXPECT_EQ(info->command_line_name, "--stm-size");
    EXPECT_EQ(info->value, "42");
    EXPECT_EQ(info->default_value, "10");
  }
  EXPECT_EQ(findOption("--stm_size"), std::nullopt);
  EXPECT_EQ(findOption("memory"), std::nullopt);
  EXPECT_EQ(findOption("--"), std::nullopt);
  EXPECT_EQ(findOption(""), std::nullopt);
}

TEST(OptionsIo, EnumsListsAndSpacesAreParsed) {
  RtabmapOptions options;
  setOption(options, "dictionary.strategy", " lsh ");
  setOption(options, "loop.likelihood", "similarity");
  EXPECT_EQ(options.dictionary.strategy, dictionary::NearestNeighborStrategy::kLsh);
  EXPECT_EQ(options.loop.likelihood, loop::LikelihoodType::kSimilarity);
  setOption(options, "bayes.prediction_coefficients", "0.1, 0.5,0.25");
  EXPECT_EQ(options.bayes.prediction_coefficients, (std::vector<double>{0.1, 0.5, 0.25}));
  setOption(options, "bayes.prediction_coefficients", "0.2 0.3\t0.4");
  EXPECT_EQ(options.bayes.prediction_coefficients, (std::vector<double>{0.2, 0.3, 0.4}));
  EXPECT_EQ(valueOf(options, "bayes.prediction_coefficients"), "0.2,0.3,0.4");
}

TEST(OptionsIo, UnknownKeyErrorNamesTheKeyAndValue) {
  RtabmapOptions options;
  try {
    setOption(options, "memory.stm_sise", "12");
    FAIL() << "no exception";
  } catch (const InvalidOptionsError& error) {
    EXPECT_NE(std::string(error.what()).find("memory.stm_sise"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("12"), std::string::npos) << error.what();
  }
  EXPECT_THROW(setOption(options, "stm_size", "12"), InvalidOptionsError);
  EXPECT_THROW(setOption(options, "", "12"), InvalidOptionsError);
}

TEST(OptionsIo, BadValuesAreRejectedAndLeaveOptionsUnchanged) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"memory.stm_size", "ten"},
      {"memory.stm_size", "1.5"},
      {"memory.stm_size", "99999999999"},
      {"memory.stm_size", ""},
      {"loop.loop_threshold", "abc"},
      {"loop.loop_threshold", "nan"},
      {"loop.loop_threshold", "inf"},
      {"loop.loop_threshold", "0.1x"},
      {"features.type", "surf"},
      {"dictionary.strategy", "KDTREE"},
      {"loop.likelihood", "tfidf"},
      {"bayes.prediction_coefficients", "0.1,,0.2"},
      {"bayes.prediction_coefficients", "0.1 x"},
      {"bayes.prediction_coefficients", "0.1,"},
  };
  for (const auto& [key, value] : bad) {
    RtabmapOptions options;
    try {
      setOption(options, key, value);
      ADD_FAILURE() << key << " = '" << value << "' accepted";
    } catch (const InvalidOptionsError& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find(key), std::string::npos) << message;
      EXPECT_NE(message.find("'" + value + "'"), std::string::npos) << message;
    }
    EXPECT_EQ(valuesByKey(options), valuesByKey(RtabmapOptions{})) << key << " = " << value;
  }
}

TEST(OptionsIo, SetOptionDoesNotValidateRanges) {
  RtabmapOptions options;
  setOption(options, "memory.stm_size", "0");
  EXPECT_EQ(options.memory.stm_size, 0);
  EXPECT_NE(options.validate(), std::nullopt);
}

TEST(OptionsIo, GraphOptionsReachTheOptimizerOptions) {
  RtabmapOptions options;
  setOption(options, "graph.optimizer", "gn");
  setOption(options, "graph.toro_iterations", "7");
  setOption(options, "graph.gn_max_iterations", "12");
  setOption(options, "graph.kernel", "cauchy");
  setOption(options, "--rejection-sigmas", "2.5");
  EXPECT_EQ(options.graph.strategy, graph::OptimizerStrategy::kGaussNewton);
  EXPECT_EQ(options.graph.toro.iterations, 7);
  EXPECT_EQ(options.graph.gauss_newton.max_iterations, 12);
  EXPECT_EQ(options.graph.gauss_newton.kernel, graph::GaussNewtonOptions::Kernel::kCauchy);
  EXPECT_DOUBLE_EQ(options.graph.rejection_sigmas, 2.5);
  EXPECT_THROW(setOption(options, "--optimizer", "g2o"), InvalidOptionsError);
  setOption(options, "graph.rejection_sigmas", "-1");
  EXPECT_NE(options.validate(), std::nullopt);
}

TEST(OptionsIo, DeprecatedAliasesMapToOurKeys) {
  const std::vector<std::pair<std::string, std::string>> aliases = {
      {"Mem/STMSize", "memory.stm_size"},
      {"Mem/RehearsalSimilarity", "memory.rehearsal_similarity"},
      {"Kp/BadSignRatio", "memory.bad_signature_ratio"},
      {"Kp/MaxFeatures", "features.max_features"},
      {"Kp/NndrRatio", "dictionary.nndr_ratio"},
      {"Rtabmap/LoopThr", "loop.loop_threshold"},
      {"Rtabmap/LoopRatio", "loop.loop_ratio"},
      {"Optimizer/Epsilon", "graph.toro_epsilon"},
      {"RGBD/OptimizeMaxError", "graph.rejection_sigmas"},
  };
  for (const auto& [alias, key] : aliases) {
    const bool integer = key == "memory.stm_size" || key == "features.max_features" ||
                         key == "graph.toro_iterations";
    const std::string value = integer ? "7" : "0.5";
    RtabmapOptions options;
    setOption(options, alias, value);
    std::map<std::string, std::string> expected = valuesByKey(RtabmapOptions{});
    expected[key] = value;
    EXPECT_EQ(valuesByKey(options), expected) << alias;
  }
  RtabmapOptions options;
  try {
    setOption(options, "Mem/STMSize", "many");
    FAIL() << "no exception";
  } catch (const InvalidOptionsError& error) {
    EXPECT_NE(std::string(error.what()).find("memory.stm_size"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("Mem/STMSize"), std::string::npos) << error.what();
  }
}

TEST(OptionsIni, ReadsSectionsDottedKeysAliasesAndComments) {
  const testing::TemporaryDirectory folder;
  const std::string path = writeFile(folder, "options.ini",
                                     "# a comment\n"
                                     "; another comment\n"
                                     "loop.loop_threshold = 0.2   # trailing comment\n"
                                     "Rtabmap/LoopRatio=0.3\n"
                                     "\n"
                                     "[memory]\n"
                                     "  stm_size   =  12  \n"
                                     "rehearsal_similarity = 0.5 ; trailing\n"
                                     "features.max_features = 300\n"
                                     "[ features ]\r\n"
                                     "type = sift\r\n"
                                     "[bayes]\n"
                                     "prediction_coefficients = 0.1, 0.4, 0.2\n");
  RtabmapOptions base;
  base.dictionary.kdtree_checks = 64;
  const RtabmapOptions options = readOptionsIni(path, base);
  EXPECT_EQ(options.loop.loop_threshold, 0.2);
  EXPECT_EQ(options.loop.loop_ratio, 0.3);
  EXPECT_EQ(options.memory.stm_size, 12);
  EXPECT_EQ(options.memory.rehearsal_similarity, 0.5);
  EXPECT_EQ(options.features.max_features, 300);
  EXPECT_EQ(options.features.type, features::FeatureType::kSift);
  EXPECT_EQ(options.bayes.prediction_coefficients, (std::vector<double>{0.1, 0.4, 0.2}));
  EXPECT_EQ(options.dictionary.kdtree_checks, 64) << "options not in the file keep the base value";
}

TEST(OptionsIni, ErrorsNameTheFileAndLine) {
  const testing::TemporaryDirectory folder;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"[memory]\nstm_size = 10\nstm_size 10\n", "expected 'name = value'"},
      {"[memory]\n\n[memroy]\n", "unknown section [memroy]"},
      {"# a\n\n[memory\n", "closing ']'"},
      {"# ok\n[loop]\nloop_treshold = 0.1\n", "loop.loop_treshold"},
      {"[loop]\n\nloop_threshold = high\n", "high"},
      {"[loop]\nloop_threshold = 0.1\n = 3\n", "missing option name"},
  };
  for (const auto& [text, expected_message] : cases) {
    const std::string path = writeFile(folder, "bad.ini", text);
    try {
      readOptionsIni(path);
      ADD_FAILURE() << "accepted:\n" << text;
    } catch (const ParseError& error) {
      EXPECT_EQ(error.path(), path);
      EXPECT_EQ(error.line(), 3U) << error.what();
      const std::string message = error.what();
      EXPECT_NE(message.find(path + ":3:"), std::string::npos) << message;
      EXPECT_NE(message.find(expected_message), std::string::npos) << message;
    }
  }
}

TEST(OptionsIni, MissingFileIsAnIoError) {
  const testing::TemporaryDirectory folder;
  EXPECT_THROW(readOptionsIni(folder.file("missing.ini")), IoError);
}

TEST(OptionsIni, ResultIsValidated) {
  const testing::TemporaryDirectory folder;
  const std::string path = writeFile(folder, "invalid.ini", "[memory]\nstm_size = 0\n");
  EXPECT_THROW(readOptionsIni(path), InvalidOptionsError);
}

TEST(OptionsIni, WriteThenReadRoundTripsEveryFieldExactly) {
  const testing::TemporaryDirectory folder;
  const RtabmapOptions written = everyFieldChanged();
  ASSERT_EQ(written.validate(), std::nullopt);
  const std::string path = folder.file("round_trip.ini");
  writeOptionsIni(written, path);
  const RtabmapOptions read = readOptionsIni(path);
  EXPECT_EQ(valuesByKey(read), valuesByKey(written));
  EXPECT_EQ(read.features.gftt_quality_level, written.features.gftt_quality_level);
  EXPECT_EQ(read.memory.rehearsal_similarity, written.memory.rehearsal_similarity);
  EXPECT_EQ(read.memory.rehearsal_max_translation, written.memory.rehearsal_max_translation);
  EXPECT_EQ(read.bayes.prediction_coefficients, written.bayes.prediction_coefficients);

  writeOptionsIni(RtabmapOptions{}, path);
  EXPECT_EQ(valuesByKey(readOptionsIni(path, written)), valuesByKey(RtabmapOptions{}));
}

TEST(OptionsIni, WritingToAMissingFolderIsAnIoError) {
  const testing::TemporaryDirectory folder;
  EXPECT_THROW(writeOptionsIni(RtabmapOptions{}, folder.file("no/such/folder.ini")), IoError);
}

TEST(OptionsIni, FormatOptionsListsEveryOptionWithItsDoc) {
  const std::string text = formatOptions(RtabmapOptions{});
  for (const OptionInfo& info : describeOptions()) {
    const std::string field = info.key.substr(info.key.find('.') + 1);
    EXPECT_NE(text.find("\n" + field + " = " + info.value + "\n"), std::string::npos) << info.key;
    EXPECT_NE(text.find(info.command_line_name + " ("), std::string::npos) << info.key;
    EXPECT_NE(text.find(info.description), std::string::npos) << info.key;
  }
  EXPECT_NE(text.find("[memory]"), std::string::npos);
}

}  // namespace
}  // namespace engram
