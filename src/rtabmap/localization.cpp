#include "localization.hpp"

#include <utility>

#include "node_geometry.hpp"
#include "stopwatch.hpp"

namespace engram {

QueryWords lookUpWords(const dictionary::VisualDictionary& dictionary,
                       const features::ImageFeatures& features) {
  QueryWords query;
  query.words.reserve(static_cast<std::size_t>(features.descriptors.rows));
  const double ratio = dictionary.options().nndr_ratio;
  for (int row = 0; row < features.descriptors.rows; ++row) {
    dictionary::WordId word = kInvalidQueryWord;
    if (dictionary.size() >= 2) {
      const auto nearest = dictionary.nearest(features.descriptors.row(row), 2);
      if (nearest.size() == 2 && nearest[0].second <= ratio * nearest[1].second)
        word = nearest[0].first;
    }
    query.words.push_back(word);
    if (word != kInvalidQueryWord) ++query.counts[word];
  }
  return query;
}

void Localizer::start(std::map<NodeId, Transform> map_poses, RecognitionState mapping) {
  active_ = true;
  map_poses_ = std::move(map_poses);
  correction_.reset();
  mapping_ = std::move(mapping);
}

RecognitionState Localizer::stop() {
  active_ = false;
  map_poses_.clear();
  correction_.reset();
  return std::move(mapping_);
}

void Localizer::localize(FrameContext& context, memory::Memory& memory,
                         const storage::Storage& storage, PlaceRecognition& recognition,
                         const memory::MemoryOptions& memory_options, int max_features) {
  const SensorData& data = context.data;
  const QueryWords query = lookUpWords(memory.dictionary(), context.features);
  // The memory's rule for a bad signature (notes section 2), on the frame's words.
  context.bad_signature =
      static_cast<double>(query.words.size()) < memory_options.bad_signature_ratio * max_features;
  context.likelihood =
      recognition.likelihood(memory, query.counts, context.bad_signature, memory.size() + 1);
  const Stopwatch stopwatch;
  context.detected = recognition.updatePosterior(memory, context.likelihood);
  context.times.posterior_ms = stopwatch.elapsedMs();
  if (context.detected) {
    context.hypothesis = recognition.hypothesis();
    const NodeId place = context.hypothesis.id;
    if (recognition.reachesThreshold(context.hypothesis) && map_poses_.count(place)) {
      context.candidate = place;
      const registration::NodeRegistration registration = recognition.verify(
          frameGeometry(context.features.keypoints, context.features.points, data), query.words,
          storedGeometry(memory, storage, place), memory.node(place)->words);
      if (registration.accepted()) {
        // The place is recognised: the frame's link to it is verified, and accepted as the
        // robot's location (nothing is added to the map: the frame has no node).
        Link link;
        link.to = place;
        link.kind = LinkKind::kGlobalLoopClosure;
        link.transform = registration.result.transform;
        link.information = registration.result.information;
        context.verification.link = link;
        context.verification.registration = registration.result;
        context.candidate_decision.accepted = true;
        context.pose = map_poses_.at(place) * registration.result.transform.inverse();
        if (data.odometry) correction_ = *context.pose * data.odometry->T_odom_robot.inverse();
      } else {
        context.verification.rejection_reason = registration.result.message;
      }
    }
  }
  if (!context.pose && correction_ && data.odometry)
    context.pose = *correction_ * data.odometry->T_odom_robot;
  if (correction_) context.map_to_odometry = *correction_;
}

}  // namespace engram
