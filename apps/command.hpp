// The `demcal` command line: one executable, one file per subcommand.
// Each subcommand registers itself with CLI11 and returns a Runner. The
// runner calls library functions, prints human text to stderr and, with
// --json, one JSON object to stdout. Errors: libraries throw; main() maps
// demcal::InputError, CLI11 parse errors and dem::SetupError to exit code 2
// with a one-line reason, dem::DivergenceError (NaN or a particle speed
// beyond the bound: the run blew up) to exit code 4, anything else to exit
// code 1. A long run stopped by SIGINT/SIGTERM exits 128 + the signal
// (130, 143) after writing its checkpoint; `demcal spout --stop-at` exits 3.
#pragma once
#include <CLI/CLI.hpp>
#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

namespace demcal::app {

struct Common {
  bool json = false;      // --json: one JSON object on stdout
  int threads = 0;        // --threads: OpenMP threads (0 = default)
};

using Runner = std::function<int()>;

// Long runs (spout, sensitivity) call this before they start: the first
// SIGINT or SIGTERM sets dem::RequestStop (the run finishes its step, writes
// a checkpoint and returns); the handler then resets itself, so a second
// signal kills at once.
void InstallStopHandlers();
// Exit status of a run ended by a stop request: 128 + signal number.
int InterruptedExitCode();

// A number for JSON: null when it is not finite (NaN, inf are not JSON).
inline nlohmann::json JsonNumber(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// Prints the JSON object (if --json) to stdout.
void EmitJson(const Common& common, const nlohmann::json& j);

// Registration functions, one per subcommand file (cmd_*.cpp). Each adds its
// subcommand to `app` and stores the runner to call when it is selected.
void RegisterVirtual(CLI::App& app, Common& common, Runner& runner);
void RegisterFit(CLI::App& app, Common& common, Runner& runner);
void RegisterCompare(CLI::App& app, Common& common, Runner& runner);
void RegisterSynth(CLI::App& app, Common& common, Runner& runner);
void RegisterDiagnose(CLI::App& app, Common& common, Runner& runner);
void RegisterDiagnoseBed(CLI::App& app, Common& common, Runner& runner);
void RegisterFixedBed(CLI::App& app, Common& common, Runner& runner);
void RegisterFill(CLI::App& app, Common& common, Runner& runner);
void RegisterSpout(CLI::App& app, Common& common, Runner& runner);
void RegisterSensitivity(CLI::App& app, Common& common, Runner& runner);
void RegisterExport(CLI::App& app, Common& common, Runner& runner);
void RegisterGci(CLI::App& app, Common& common, Runner& runner);
void RegisterReport(CLI::App& app, Common& common, Runner& runner);

}  // namespace demcal::app
