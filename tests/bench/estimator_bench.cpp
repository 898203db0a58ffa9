// Speed of the ceiling estimator against OpenCV Canny + HoughLines on the same frame, one thread, same
// process. Targets (issue 15): the full estimate at most 0.3 of the baseline's time, the tracked one 0.1, at
// 320 × 240 and 640 × 480.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/sim/ceiling_renderer.h"
#include "core/vision/ceiling_estimator.h"

namespace {

using aumer::vision::CeilingEstimator;
using aumer::vision::EstimatorSettings;

EstimatorSettings settings_for(int width) {
  EstimatorSettings settings;
  if (width != settings.camera.width)
    settings.camera = settings.camera.scaled(width / double(settings.camera.width));
  return settings;
}

const cv::Mat& frame(int width) {
  static std::map<int, cv::Mat> frames;
  auto& f = frames[width];
  if (f.empty()) {
    aumer::sim::CameraPoseInWorld pose;
    pose.x_m = 0.07;
    pose.yaw_rad = 0.09;
    f = aumer::sim::render_ceiling(settings_for(width).camera, pose, aumer::sim::CeilingScene::corridor(),
                                   aumer::sim::SensorEffects::realistic());
  }
  return f;
}

void BM_CannyHoughLines(benchmark::State& state) {
  const cv::Mat& gray = frame(int(state.range(0)));
  cv::Mat edges;
  std::vector<cv::Vec2f> lines;
  for (auto _ : state) {
    cv::Canny(gray, edges, 50, 150);
    cv::HoughLines(edges, lines, 1.0, CV_PI / 180.0, gray.rows / 4);
    benchmark::DoNotOptimize(lines.data());
  }
}

void BM_Estimate(benchmark::State& state) {
  const cv::Mat& gray = frame(int(state.range(0)));
  CeilingEstimator estimator(settings_for(int(state.range(0))));
  for (auto _ : state) {
    auto pose = estimator.estimate(gray);
    if (!pose.ok) state.SkipWithError(pose.error.c_str());
    benchmark::DoNotOptimize(pose);
  }
}

// The full estimate that also measures the roll from the cross tees: the engine's until its first pose, and
// `aumer estimate --measure-roll` (no target: the full estimate's is met by the search the engine repeats
// after a loss; the ratio is reported for the README's figure).
void BM_EstimateMeasuringRoll(benchmark::State& state) {
  const cv::Mat& gray = frame(int(state.range(0)));
  CeilingEstimator estimator(settings_for(int(state.range(0))));
  for (auto _ : state) {
    auto pose = estimator.estimate(gray, nullptr, true);
    if (!pose.ok || !std::isfinite(pose.roll_offset_rad)) state.SkipWithError("no pose or no roll");
    benchmark::DoNotOptimize(pose);
  }
}

void BM_EstimateTracked(benchmark::State& state) {
  const cv::Mat& gray = frame(int(state.range(0)));
  CeilingEstimator estimator(settings_for(int(state.range(0))));
  const auto first = estimator.estimate(gray);
  const auto prior = first.predict(0.0, 0.0, estimator.settings().ceiling);
  for (auto _ : state) {
    auto pose = estimator.estimate(gray, &prior);
    if (!pose.tracked) state.SkipWithError("tracking lost");
    benchmark::DoNotOptimize(pose);
  }
}

void BM_Thesis(benchmark::State& state) {
  const cv::Mat& gray = frame(int(state.range(0)));
  const EstimatorSettings settings = settings_for(int(state.range(0)));
  for (auto _ : state) {
    auto pose = aumer::vision::estimate_thesis(settings, gray);
    benchmark::DoNotOptimize(pose);
  }
}

// The simulated camera (hal::SimCamera's CeilingRenderer: one ray per pixel, analytic coverage) against the
// reference renderer (render_ceiling: 4 × 4 rays per pixel) on the same pose and the realistic effects.
aumer::sim::CameraPoseInWorld bench_pose(int i) {
  aumer::sim::CameraPoseInWorld pose;
  pose.x_m = 0.07 + 0.01 * (i % 7);
  pose.y_m = 0.013 * (i % 101);
  pose.yaw_rad = 0.09;
  return pose;
}

void BM_RenderReference(benchmark::State& state) {
  const EstimatorSettings settings = settings_for(int(state.range(0)));
  const auto scene = aumer::sim::CeilingScene::corridor();
  int i = 0;
  for (auto _ : state) {
    cv::Mat image = aumer::sim::render_ceiling(settings.camera, bench_pose(i++), scene,
                                               aumer::sim::SensorEffects::realistic());
    benchmark::DoNotOptimize(image.data);
  }
}

void BM_Render(benchmark::State& state) {
  const EstimatorSettings settings = settings_for(int(state.range(0)));
  aumer::sim::CeilingRenderer renderer(settings.camera, aumer::sim::CeilingScene::corridor());
  int i = 0;
  for (auto _ : state) {
    aumer::sim::SensorEffects effects = aumer::sim::SensorEffects::realistic();
    effects.seed = std::uint64_t(i);
    cv::Mat image = renderer.render(bench_pose(i++), effects);
    benchmark::DoNotOptimize(image.data);
  }
}

// The same without the sensor effects' filters and noise: the geometry's share.
void BM_RenderClean(benchmark::State& state) {
  const EstimatorSettings settings = settings_for(int(state.range(0)));
  aumer::sim::CeilingRenderer renderer(settings.camera, aumer::sim::CeilingScene::corridor());
  int i = 0;
  for (auto _ : state) {
    cv::Mat image = renderer.render(bench_pose(i++), aumer::sim::SensorEffects::clean());
    benchmark::DoNotOptimize(image.data);
  }
}

BENCHMARK(BM_RenderReference)->Arg(320)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Render)->Arg(320)->Arg(640)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderClean)->Arg(320)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CannyHoughLines)->Arg(320)->Arg(640)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Estimate)->Arg(320)->Arg(640)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EstimateTracked)->Arg(320)->Arg(640)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EstimateMeasuringRoll)->Arg(320)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Thesis)->Arg(320)->Arg(640)->Unit(benchmark::kMicrosecond);

// Console output plus the ratios the targets are stated in.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    // CPU time, and the least over repetitions (--benchmark_repetitions): what other processes on a shared
    // machine add (cache and core contention) only ever slows a run down.
    for (const Run& run : runs)
      if (!run.error_occurred && run.run_type == Run::RT_Iteration) {
        const auto [it, inserted] = seconds_.emplace(run.benchmark_name(), run.GetAdjustedCPUTime());
        if (!inserted) it->second = std::min(it->second, run.GetAdjustedCPUTime());
      }
    ConsoleReporter::ReportRuns(runs);
  }
  int summarise() const {
    int failures = 0;
    for (const char* size : {"320", "640"}) {
      const auto baseline = seconds_.find(std::string("BM_CannyHoughLines/") + size);
      if (baseline == seconds_.end()) continue;
      for (const char* name :
           {"BM_Estimate/", "BM_EstimateTracked/", "BM_EstimateMeasuringRoll/", "BM_Thesis/"}) {
        const auto it = seconds_.find(std::string(name) + size);
        if (it == seconds_.end()) continue;
        const double ratio = it->second / baseline->second;
        // Issue 15's targets: the full estimate within 0.3 of the baseline, the tracked one within 0.1, at
        // both sizes. The gate is 1.5 × the target: CPU-time ratios on a shared machine move by ±30 %.
        const double target = std::string(name) == "BM_Estimate/"          ? 0.3
                              : std::string(name) == "BM_EstimateTracked/" ? 0.1
                                                                           : 0.0;
        std::printf("ratio %s%s / Canny+HoughLines = %.3f", name, size, ratio);
        if (target > 0) std::printf("  (target <= %.1f: %s)", target, ratio <= target ? "met" : "MISSED");
        std::printf("\n");
        if (target > 0 && ratio > 1.5 * target) ++failures;
      }
    }
    // The simulated camera against the reference renderer, same pose and effects: a guard against the fast
    // path falling back to per-sample work (it was 0.04–0.06 when added; the sim's speed is set by it).
    const auto reference = seconds_.find("BM_RenderReference/320"), fast = seconds_.find("BM_Render/320");
    if (reference != seconds_.end() && fast != seconds_.end()) {
      const double ratio = fast->second / reference->second;
      std::printf("ratio BM_Render/320 / BM_RenderReference/320 = %.3f%s\n", ratio,
                  ratio <= 0.1 ? "  (target <= 0.1: met)" : "  (target <= 0.1: MISSED)");
      if (ratio > 0.1) ++failures;
    }
    return failures;
  }

 private:
  std::map<std::string, double> seconds_;
};

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one thread, for the baseline and the estimator alike
  // Repetitions of all benchmarks interleaved in random order by default (a flag given on the command line
  // still wins): a ratio's two sides are then measured across the same stretch of time, so a machine whose
  // speed drifts (a shared host) moves both, where back-to-back blocks of repetitions let the drift into
  // the ratio. On this 2-core VM the same binary measured 280 and 371 µs a few seconds apart.
  std::vector<char*> args(argv, argv + argc);
  char interleave[] = "--benchmark_enable_random_interleaving=true";
  args.insert(args.begin() + 1, interleave);
  int count = static_cast<int>(args.size());
  benchmark::Initialize(&count, args.data());
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  return reporter.summarise() == 0 ? 0 : 1;
}
