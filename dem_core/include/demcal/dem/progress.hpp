// Progress of a long run on stderr: one line, rewritten in place,
// with the percentage, the rate and the time left, e.g.
//   fit launch_ramp: table 1: 41 % (123 of 300 DEM runs, 38.2 /s, 5 s left)
// Off unless the application enables it: apps/ enables it when stderr is a
// terminal and --json is not given, so logs, pipes, tests and JSON output
// stay free of it. Libraries create a Progress around any loop that may run
// longer than a few seconds; with the switch off it costs an atomic add.
#pragma once
#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

namespace demcal::dem {

// The process-wide switch (default off).
void SetProgressEnabled(bool enabled) noexcept;
bool ProgressEnabled() noexcept;
// True when file descriptor 2 is a terminal (isatty).
bool StderrIsTerminal() noexcept;

class Progress {
 public:
  // label: what runs; total: units of work (<= 0: unknown, then the line
  // shows the count and the rate only); unit: what is counted ("DEM runs",
  // "s simulated"). Thread-safe: Add/Set may be called from OpenMP threads.
  Progress(std::string label, double total, std::string unit);
  ~Progress();  // Finish()
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  void Add(double amount = 1.0);
  void Set(double done);
  // Clears the line (when anything was printed) so the caller's own summary
  // follows on a clean line; idempotent.
  void Finish();

 private:
  void MaybePrint(double done, bool force);
  std::string label_, unit_;
  double total_;
  std::atomic<double> done_{0.0};
  std::chrono::steady_clock::time_point t0_, last_;
  std::mutex mu_;
  bool printed_ = false, finished_ = false, enabled_;
};

// The line Progress prints (without the carriage return); for tests.
std::string FormatProgressLine(const std::string& label, double done, double total, const std::string& unit,
                               double elapsed_s);

}  // namespace demcal::dem
