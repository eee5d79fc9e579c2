#include "lcd_benchmark.hpp"

#include <engram/core/errors.hpp>
#include <engram/io/image_sequence.hpp>

#include "command_line.hpp"
#include "tool_output.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <vector>

namespace lcd_benchmark {
namespace {

// The columns: the total, then every stage of process() from the one list of stages.
constexpr std::size_t kColumns = 1 + engram::kStages.size();
const std::array<std::string, kColumns>& columnNames() {
  static const std::array<std::string, kColumns> names = [] {
    std::array<std::string, kColumns> list;
    list[0] = "total";
    for (std::size_t k = 0; k < engram::kStages.size(); ++k) {
      const std::string name = engram::kStages[k].name;
      list[k + 1] = name.substr(0, name.size() - 3);  // without "_ms"
    }
    return list;
  }();
  return names;
}
std::array<double, kColumns> stageTimes(const engram::StageTimes& t) {
  std::array<double, kColumns> times{};
  times[0] = t.total_ms;
  for (std::size_t k = 0; k < engram::kStages.size(); ++k) {
    times[k + 1] = t.*engram::kStages[k].time;
  }
  return times;
}

struct Bucket {
  std::size_t frames = 0;
  std::array<double, kColumns> sum{};
  std::array<double, kColumns> max{};
  std::size_t dictionary_size = 0;  // At the bucket's last frame.
};

void printTable(const std::map<std::size_t, Bucket>& buckets, std::size_t width) {
  std::printf("%-11s %6s", "wm nodes", "frames");
  for (const std::string& name : columnNames()) std::printf(" %17s", name.c_str());
  std::printf(" %10s\n%-18s", "dictionary", "");
  for (std::size_t stage = 0; stage < kColumns; ++stage) std::printf(" %8s %8s", "mean", "max");
  std::printf(" %10s\n", "words");
  for (const auto& [index, bucket] : buckets) {
    const std::string range =
        std::to_string(index * width) + "-" + std::to_string((index + 1) * width - 1);
    std::printf("%-11s %6zu", range.c_str(), bucket.frames);
    for (std::size_t stage = 0; stage < kColumns; ++stage) {
      std::printf(" %8.2f %8.2f", bucket.sum[stage] / static_cast<double>(bucket.frames),
                  bucket.max[stage]);
    }
    std::printf(" %10zu\n", bucket.dictionary_size);
  }
}

}  // namespace

cv::Mat transformForPass(const cv::Mat& image, int pass) {
  cv::Mat result = image.clone();
  constexpr std::array<double, 3> kShears = {0.0, 0.6, -0.6};
  const double shear = kShears[static_cast<std::size_t>((pass / 4) % 3)];
  if (shear != 0.0) {
    const cv::Matx23d matrix(1.0, shear, -shear * 0.5 * (image.rows - 1), 0.0, 1.0, 0.0);
    cv::warpAffine(image, result, matrix, image.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  }
  if (pass % 2 == 1) cv::flip(result, result, 1);
  if ((pass / 2) % 2 == 1) cv::bitwise_not(result, result);
  return result;
}

void run(const Arguments& arguments) {
  std::vector<engram::SensorData> images;
  const std::unique_ptr<engram::io::ImageSource> source =
      engram::io::openImageFolder(arguments.path);
  while (std::optional<engram::SensorData> data = source->next()) images.push_back(*data);
  if (images.empty()) throw engram_tools::UsageError("no image in '" + arguments.path + "'");

  std::FILE* csv = nullptr;
  if (arguments.csv_path) {
    csv = std::fopen(arguments.csv_path->c_str(), "w");
    if (csv == nullptr) throw engram::IoError(*arguments.csv_path, "cannot open for writing");
    std::fprintf(csv, "frame,pass,image,wm_size,ltm_size,dictionary_size,words,loop_frame");
    for (const std::string& name : columnNames()) std::fprintf(csv, ",%s_ms", name.c_str());
    std::fprintf(csv, "\n");
  }

  engram::Rtabmap rtabmap(arguments.options);
  std::map<std::size_t, Bucket> buckets;
  std::size_t loop_closures = 0;
  engram::ProcessResult last;
  engram_tools::ProgressLine progress(static_cast<std::size_t>(arguments.passes) * images.size(),
                                      true);
  for (int pass = 0; pass < arguments.passes; ++pass) {
    for (std::size_t image = 0; image < images.size(); ++image) {
      engram::SensorData data;
      data.id = static_cast<std::int64_t>(rtabmap.framesProcessed() + 1);
      data.stamp = static_cast<double>(data.id - 1);  // 1 Hz, as the samples were taken.
      data.image = transformForPass(images[image].image, pass);
      last = rtabmap.process(data);
      const engram::memory::Node* loop = last.loop_closure_id == engram::kInvalidNodeId
                                             ? nullptr
                                             : rtabmap.memory().node(last.loop_closure_id);
      loop_closures += loop != nullptr ? 1 : 0;
      const std::array<double, kColumns> times = stageTimes(last.times);
      Bucket& bucket = buckets[last.working_memory_size / arguments.bucket];
      ++bucket.frames;
      for (std::size_t stage = 0; stage < kColumns; ++stage) {
        bucket.sum[stage] += times[stage];
        bucket.max[stage] = std::max(bucket.max[stage], times[stage]);
      }
      bucket.dictionary_size = last.dictionary_size;
      progress.update(rtabmap.framesProcessed(), "WM " + std::to_string(last.working_memory_size));
      if (csv != nullptr) {
        std::fprintf(csv, "%lld,%d,%zu,%zu,%zu,%zu,%zu,%lld", static_cast<long long>(data.id), pass,
                     image + 1, last.working_memory_size, last.long_term_memory_size,
                     last.dictionary_size, last.words,
                     static_cast<long long>(loop != nullptr ? loop->frame_id : 0));
        for (const double time : times) std::fprintf(csv, ",%.4f", time);
        std::fprintf(csv, "\n");
      }
    }
  }
  progress.finish();
  if (csv != nullptr && std::fclose(csv) != 0) {
    throw engram::IoError(*arguments.csv_path, "write failed");
  }
  std::printf(
      "%zu frames (%d passes x %zu images), %zu loop closures, WM %zu, LTM %zu, dictionary %zu\n",
      rtabmap.framesProcessed(), arguments.passes, images.size(), loop_closures,
      last.working_memory_size, last.long_term_memory_size, last.dictionary_size);
  std::printf("times in ms per frame, by WM size after the frame\n");
  printTable(buckets, arguments.bucket);
}

}  // namespace lcd_benchmark
