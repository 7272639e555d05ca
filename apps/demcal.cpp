// demcal: calibrate and test DEM / CFD-DEM contact coefficients.
#include <omp.h>

#include <csignal>
#include <cstdio>
#include <iostream>

#include "demcal/dem/progress.hpp"
#include <cstdlib>
#include <string>
#include "command.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/dem/durable_file.hpp"
#include "demcal/dem/types.hpp"

namespace demcal::app {

void EmitJson(const Common& common, const nlohmann::json& j) {
  if (common.json) std::cout << j.dump(2) << std::endl;
}

namespace {
void OnStopSignal(int sig) { demcal::dem::RequestStop(sig); }  // async-signal-safe (lock-free atomic)
}  // namespace

void InstallStopHandlers() {
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;  // a second signal takes the default action (terminate)
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int InterruptedExitCode() { return 128 + demcal::dem::StopSignal(); }

}  // namespace demcal::app

int main(int argc, char** argv) {
  using namespace demcal::app;
  CLI::App app{"demcal: virtual bench tests, coefficient fitting, discrepancy diagnosis and CFD-DEM spouted beds"};
  app.require_subcommand(1);
  Common common;
  Runner runner;
  RegisterVirtual(app, common, runner);
  RegisterFit(app, common, runner);
  RegisterCompare(app, common, runner);
  RegisterSynth(app, common, runner);
  RegisterDiagnose(app, common, runner);
  RegisterDiagnoseBed(app, common, runner);
  RegisterFixedBed(app, common, runner);
  RegisterFill(app, common, runner);
  RegisterSpout(app, common, runner);
  RegisterSensitivity(app, common, runner);
  RegisterExport(app, common, runner);
  RegisterGci(app, common, runner);
  RegisterReport(app, common, runner);
  for (CLI::App* sub : app.get_subcommands({})) {
    sub->add_flag("--json", common.json, "print one JSON object on stdout (human text goes to stderr)");
    sub->add_option("--threads", common.threads, "OpenMP threads inside one simulation (default: all cores)");
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "demcal: %s\n", e.what());
    return 2;
  }
  if (common.threads > 0) omp_set_num_threads(common.threads);
  // Progress lines (dem/progress.hpp): only for a person watching a terminal,
  // unless DEMCAL_PROGRESS=1 (on, also into a log file or with --json: the
  // lines go to stderr) or DEMCAL_PROGRESS=0 (off).
  const char* progress_env = std::getenv("DEMCAL_PROGRESS");
  const std::string progress_mode = progress_env ? progress_env : "";
  demcal::dem::SetProgressEnabled(progress_mode == "1"   ? true
                                  : progress_mode == "0" ? false
                                                         : !common.json && demcal::dem::StderrIsTerminal());
  try {
    return runner ? runner() : 2;
  } catch (const demcal::InputError& e) {
    std::fprintf(stderr, "demcal: %s\n", e.what());
    return 2;
  } catch (const demcal::dem::SetupError& e) {
    std::fprintf(stderr, "demcal: %s\n", e.what());
    return 2;
  } catch (const demcal::dem::DivergenceError& e) {
    std::fprintf(stderr, "demcal: the simulation diverged: %s\n", e.what());
    return 4;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "demcal: error: %s\n", e.what());
    return 1;
  }
}
