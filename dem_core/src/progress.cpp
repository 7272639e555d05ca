#include "demcal/dem/progress.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace demcal::dem {
namespace {
std::atomic<bool> g_enabled{false};
constexpr double kPrintInterval_s = 0.5;

// "7 s", "3 min 05 s", "1 h 12 min".
std::string Duration(double s) {
  char buf[48];
  if (!std::isfinite(s) || s < 0) return "?";
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%.0f s", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof buf, "%d min %02d s", static_cast<int>(s / 60), static_cast<int>(std::fmod(s, 60.0)));
  } else {
    std::snprintf(buf, sizeof buf, "%d h %02d min", static_cast<int>(s / 3600),
                  static_cast<int>(std::fmod(s, 3600.0) / 60));
  }
  return buf;
}

// A count at a precision that means something: integers as integers, else 3 significant digits.
std::string Count(double v) {
  char buf[48];
  if (std::abs(v - std::round(v)) < 1e-9 || std::abs(v) >= 100) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
  } else {
    std::snprintf(buf, sizeof buf, "%.3g", v);
  }
  return buf;
}
}  // namespace

void SetProgressEnabled(bool enabled) noexcept { g_enabled = enabled; }
bool ProgressEnabled() noexcept { return g_enabled; }
bool StderrIsTerminal() noexcept { return isatty(STDERR_FILENO) == 1; }

std::string FormatProgressLine(const std::string& label, double done, double total, const std::string& unit,
                               double elapsed_s) {
  const double rate = elapsed_s > 0 ? done / elapsed_s : 0.0;
  char rate_buf[48];
  std::snprintf(rate_buf, sizeof rate_buf, rate >= 10 ? "%.0f /s" : "%.2g /s", rate);
  std::string line = label + ": ";
  if (total > 0) {
    const double f = std::min(1.0, std::max(0.0, done / total));
    char pct[16];
    std::snprintf(pct, sizeof pct, "%.0f %%", 100.0 * f);
    line += std::string(pct) + " (" + Count(done) + " of " + Count(total) + " " + unit + ", " + rate_buf + ", " +
            (rate > 0 ? Duration((total - done) / rate) + " left" : std::string("time left unknown")) + ")";
  } else {
    line += Count(done) + " " + unit + " (" + rate_buf + ", " + Duration(elapsed_s) + ")";
  }
  return line;
}

Progress::Progress(std::string label, double total, std::string unit)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      t0_(std::chrono::steady_clock::now()),
      last_(t0_),
      enabled_(g_enabled) {}

Progress::~Progress() { Finish(); }

void Progress::Add(double amount) {
  double cur = done_.load(std::memory_order_relaxed);
  while (!done_.compare_exchange_weak(cur, cur + amount, std::memory_order_relaxed)) {
  }
  if (enabled_) MaybePrint(cur + amount, false);
}

void Progress::Set(double done) {
  done_.store(done, std::memory_order_relaxed);
  if (enabled_) MaybePrint(done, false);
}

void Progress::MaybePrint(double done, bool force) {
  const auto now = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;  // another thread prints
  if (!force && std::chrono::duration<double>(now - last_).count() < kPrintInterval_s) return;
  if (!force && !printed_ && std::chrono::duration<double>(now - t0_).count() < 2 * kPrintInterval_s) return;
  last_ = now;
  const std::string line =
      FormatProgressLine(label_, done, total_, unit_, std::chrono::duration<double>(now - t0_).count());
  std::fprintf(stderr, "\r%s\033[K", line.c_str());
  std::fflush(stderr);
  printed_ = true;
}

void Progress::Finish() {
  if (!enabled_) return;
  std::lock_guard<std::mutex> lock(mu_);
  if (finished_) return;
  finished_ = true;
  if (printed_) {
    std::fprintf(stderr, "\r\033[K");  // the caller's own summary line follows
    std::fflush(stderr);
  }
}

}  // namespace demcal::dem
