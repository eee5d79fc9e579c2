#include "engram/rtabmap.hpp"

#include <chrono>
#include <utility>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "engram/loop/likelihood.hpp"

namespace engram {
namespace {
class Stopwatch {
 public:
  double elapsedMs() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};
}  // namespace

std::optional<std::string> RtabmapOptions::validate() const {
  if (auto error = features.validate()) return error;
  if (auto error = dictionary.validate()) return error;
  if (auto error = memory.validate()) return error;
  if (auto error = bayes.validate()) return error;
  return loop.validate();
}

struct Rtabmap::Impl {
  explicit Impl(const RtabmapOptions& opts)
      : options(opts),
        extractor(opts.features),
        memory(opts.memory, opts.dictionary, opts.features.max_features),
        filter(opts.bayes) {}

  // The stages of process(), in order (docs/architecture.md).
  features::ImageFeatures extractFeatures(const SensorData& data, ProcessResult& result) const;
  memory::UpdateResult updateMemory(const SensorData& data, const features::ImageFeatures& features,
                                    ProcessResult& result);
  std::map<NodeId, double> computeLikelihood(NodeId query, ProcessResult& result) const;
  bool updatePosterior(const std::map<NodeId, double>& likelihood, ProcessResult& result);
  void selectLoopHypothesis(NodeId query, bool detected, ProcessResult& result);

  RtabmapOptions options;
  features::FeatureExtractor extractor;
  memory::Memory memory;
  loop::BayesFilter filter;
  std::size_t frames_processed = 0;
  double previous_hypothesis_value = 0.0;
};

features::ImageFeatures Rtabmap::Impl::extractFeatures(const SensorData& data, ProcessResult& result) const {
  const Stopwatch stopwatch;
  features::ImageFeatures features = extractor.extract(data);
  result.words = features.keypoints.size();
  result.times.features_ms = stopwatch.elapsedMs();
  return features;
}

memory::UpdateResult Rtabmap::Impl::updateMemory(const SensorData& data,
                                                 const features::ImageFeatures& features,
                                                 ProcessResult& result) {
  const Stopwatch stopwatch;
  memory::UpdateResult update = memory.update(data, features);
  result.node_id = update.node_id;
  result.rehearsal_merged = update.merged;
  result.rehearsal_similarity = update.rehearsal_similarity;
  result.bad_signature = memory.node(update.node_id)->bad;
  result.times.memory_ms = stopwatch.elapsedMs();
  return update;
}

// Notes section 4: raw TF-IDF (or similarity) scores of the non-bad WM nodes, adjusted with
// the virtual place. Empty when the frame's node is bad or WM is empty: no detection then.
std::map<NodeId, double> Rtabmap::Impl::computeLikelihood(NodeId query, ProcessResult& result) const {
  const Stopwatch stopwatch;
  const memory::Node& node = *memory.node(query);
  std::vector<NodeId> candidates;
  if (!node.bad) {
    for (NodeId id : memory.workingMemory()) {
      if (!memory.node(id)->bad) candidates.push_back(id);
    }
  }
  std::map<NodeId, double> likelihood;
  if (!candidates.empty()) {
    loop::LikelihoodInput input;
    input.query_words = &node.word_counts;
    input.candidates = &candidates;
    input.references = [this](dictionary::WordId word) -> const dictionary::WordReferences& {
      return memory.dictionary().references(word);
    };
    input.word_count = [this](NodeId id) { return memory.node(id)->wordCount(); };
    input.total_nodes = memory.size();
    likelihood = loop::adjustLikelihood(loop::computeRawLikelihood(options.loop.likelihood, input));
  }
  result.times.likelihood_ms = stopwatch.elapsedMs();
  return likelihood;
}

// Returns false when the frame has no likelihood (bad signature, empty WM): no detection then.
bool Rtabmap::Impl::updatePosterior(const std::map<NodeId, double>& likelihood, ProcessResult& result) {
  const Stopwatch stopwatch;
  if (!likelihood.empty()) {
    const loop::NeighborhoodFunction neighborhood = [this](NodeId id, int max_depth) {
      return memory.neighborhood(id, max_depth);
    };
    filter.update(memory.workingMemory(), likelihood, neighborhood, memory.takeChangedNodes());
  }
  result.times.posterior_ms = stopwatch.elapsedMs();
  return !likelihood.empty();
}

// Appearance-only acceptance (notes section 4): a hypothesis >= H (and passing the optional
// ratio test) becomes a global loop-closure link; the geometric check arrives with the
// registration module.
// A hypothesis already linked to the frame's node (its odometry neighbour, possible with S = 1)
// is the previous place, not a loop closure.
void Rtabmap::Impl::selectLoopHypothesis(NodeId query, bool detected, ProcessResult& result) {
  const Stopwatch stopwatch;
  if (!detected) {  // The posterior is the previous frame's: no hypothesis for this one.
    result.times.hypothesis_ms = stopwatch.elapsedMs();
    return;
  }
  const loop::Hypothesis hypothesis = loop::selectHypothesis(filter.posterior());
  result.hypothesis_id = hypothesis.id;
  result.hypothesis_value = hypothesis.value;
  const bool passes_ratio = hypothesis.value >= options.loop.loop_ratio * previous_hypothesis_value;
  const bool already_linked =
      hypothesis.id != kInvalidNodeId && memory.node(query)->links.count(hypothesis.id) > 0;
  if (!result.bad_signature && hypothesis.id != kInvalidNodeId && !already_linked &&
      hypothesis.value >= options.loop.loop_threshold && passes_ratio) {
    Link link;
    link.from = query;
    link.to = hypothesis.id;
    link.kind = LinkKind::kGlobalLoopClosure;
    memory.addLoopClosure(link);
    result.loop_closure_id = hypothesis.id;
  }
  previous_hypothesis_value = hypothesis.value;
  result.times.hypothesis_ms = stopwatch.elapsedMs();
}

Rtabmap::Rtabmap(const RtabmapOptions& options) {
  requireValid(options);
  impl_ = std::make_unique<Impl>(options);
}

Rtabmap::~Rtabmap() = default;
Rtabmap::Rtabmap(Rtabmap&&) noexcept = default;
Rtabmap& Rtabmap::operator=(Rtabmap&&) noexcept = default;

ProcessResult Rtabmap::process(const SensorData& data) {
  const Stopwatch stopwatch;
  if (std::optional<std::string> error = data.validate()) throw DataError(*error);
  if (data.image.empty()) {
    throw DataError("frame " + std::to_string(data.id) + ": image is empty, violated: every frame has an image");
  }
  Impl& system = *impl_;
  ProcessResult result;
  const features::ImageFeatures features = system.extractFeatures(data, result);
  const memory::UpdateResult update = system.updateMemory(data, features, result);
  const std::map<NodeId, double> likelihood = system.computeLikelihood(update.node_id, result);
  const bool detected = system.updatePosterior(likelihood, result);
  system.selectLoopHypothesis(update.node_id, detected, result);

  result.frames_processed = ++system.frames_processed;
  result.working_memory_size = system.memory.workingMemory().size();
  result.short_term_memory_size = system.memory.shortTermMemory().size();
  result.dictionary_size = system.memory.dictionary().size();
  result.times.total_ms = stopwatch.elapsedMs();
  return result;
}

std::size_t Rtabmap::framesProcessed() const { return impl_->frames_processed; }

const RtabmapOptions& Rtabmap::options() const { return impl_->options; }

const memory::Memory& Rtabmap::memory() const { return impl_->memory; }

const std::map<NodeId, double>& Rtabmap::posterior() const { return impl_->filter.posterior(); }

}  // namespace engram
