#pragma once
// A progress bar with rate and ETA for long runs. It draws on stderr only
// when stderr is a terminal (or when forced), so logs and CI stay clean.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace omc {

struct ProgressOptions {
  std::string label = "";      ///< printed before the bar
  std::string unit = "items";  ///< e.g. "frames"
  bool force = false;          ///< draw even when stderr is not a terminal
  double min_interval_s = 0.2; ///< redraw at most this often
};

class ProgressBar {
 public:
  ProgressBar(std::int64_t total, ProgressOptions options = {});
  ~ProgressBar();
  /// Thread-safe; cheap when no redraw is due.
  void advance(std::int64_t n = 1);
  /// Draws the final state and a newline (called by the destructor too).
  void finish();
  double elapsed_seconds() const;

 private:
  void draw(bool final_draw);
  std::int64_t total_;
  ProgressOptions options_;
  std::atomic<std::int64_t> done_{0};
  bool enabled_ = false;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
  std::mutex mutex_;
};

}  // namespace omc
