#include "openmocap/core/progress.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>

namespace omc {

ProgressBar::ProgressBar(std::int64_t total, ProgressOptions options)
    : total_(total), options_(std::move(options)) {
  enabled_ = options_.force || ::isatty(STDERR_FILENO);
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

ProgressBar::~ProgressBar() { finish(); }

double ProgressBar::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void ProgressBar::advance(std::int64_t n) {
  done_ += n;
  if (!enabled_) return;
  auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_draw_).count() < options_.min_interval_s) return;
  std::lock_guard lock(mutex_);
  if (std::chrono::duration<double>(now - last_draw_).count() < options_.min_interval_s) return;
  last_draw_ = now;
  draw(false);
}

void ProgressBar::finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (enabled_) draw(true);
}

void ProgressBar::draw(bool final_draw) {
  const std::int64_t done = done_.load();
  const double elapsed = elapsed_seconds();
  const double frac = total_ > 0 ? std::min(1.0, static_cast<double>(done) / total_) : 0.0;
  const int width = 30;
  const int filled = static_cast<int>(frac * width);
  const double rate = elapsed > 0 ? done / elapsed : 0.0;
  const double eta = rate > 0 && total_ > done ? (total_ - done) / rate : 0.0;
  std::string bar(filled, '#');
  bar.append(width - filled, '.');
  std::fprintf(stderr, "\r%s [%s] %3.0f%% %lld/%lld %s  %.0f %s/s  ETA %s%s",
               options_.label.c_str(), bar.c_str(), frac * 100.0, static_cast<long long>(done),
               static_cast<long long>(total_), options_.unit.c_str(), rate, options_.unit.c_str(),
               fmt::format("{}:{:02d}", static_cast<int>(eta) / 60, static_cast<int>(eta) % 60).c_str(),
               final_draw ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace omc
