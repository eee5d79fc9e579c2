#include "engram/rtabmap.hpp"

#include <chrono>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"

namespace engram {

std::optional<std::string> RtabmapOptions::validate() const { return std::nullopt; }

struct Rtabmap::Impl {
  explicit Impl(const RtabmapOptions& opts) : options(opts) {}

  RtabmapOptions options;
  std::size_t frames_processed = 0;
};

Rtabmap::Rtabmap(const RtabmapOptions& options) {
  requireValid(options);
  impl_ = std::make_unique<Impl>(options);
}

Rtabmap::~Rtabmap() = default;
Rtabmap::Rtabmap(Rtabmap&&) noexcept = default;
Rtabmap& Rtabmap::operator=(Rtabmap&&) noexcept = default;

ProcessResult Rtabmap::process(const SensorData& data) {
  const auto start = std::chrono::steady_clock::now();
  if (std::optional<std::string> error = data.validate()) throw DataError(*error);
  if (data.image.empty()) {
    throw DataError("frame " + std::to_string(data.id) + ": image is empty, violated: every frame has an image");
  }
  ProcessResult result;
  result.frames_processed = ++impl_->frames_processed;
  result.total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return result;
}

std::size_t Rtabmap::framesProcessed() const { return impl_->frames_processed; }

const RtabmapOptions& Rtabmap::options() const { return impl_->options; }

}  // namespace engram
