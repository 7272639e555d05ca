// demcal report DIR: one self-contained HTML page (figures embedded as
// base64 PNG data URIs, no network) from a main-job folder (out/ of
// scripts/run_main_job.sh) or a study folder (spout holds, spout ramp,
// sensitivity, fit/diagnose JSON files). The page is assembled by
// scripts/demcal_report.py with Debian's python3-matplotlib under
// /usr/bin/python3 (design.md section 3); this command only finds the
// script, runs it and passes its exit status on (0 written, 2 bad input:
// no folder or none of the known inputs in it, 3 matplotlib missing).
// docs/tutorial.md and README "Report" describe the sections.
#include <spawn.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "command.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"

extern char** environ;

namespace demcal::app {

namespace {

std::string ReportScript() {
  if (const char* s = std::getenv("DEMCAL_REPORT_SCRIPT"); s && *s) return s;
  const std::filesystem::path geo(calib::DefaultSpoutedBedGeometryPath());
  return (geo.parent_path().parent_path().parent_path() / "scripts" / "demcal_report.py").string();
}

}  // namespace

void RegisterReport(CLI::App& app, Common& common, Runner& runner) {
  struct Args {
    std::string dir, out, title;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "report", "one self-contained HTML page (fits, residuals, causes, outliers, curves, P(spouting), solid fraction, "
                "sensitivity, set comparison) from a main-job or study folder");
  sub->add_option("dir", a->dir, "main-job folder (out/ of scripts/run_main_job.sh) or study folder")->required();
  sub->add_option("--out", a->out, "HTML file to write (default DIR/report.html)");
  sub->add_option("--title", a->title, "page title (default: 'demcal report: DIR')");
  sub->callback([&runner, &common, a] {
    runner = [&common, a] {
      if (!std::filesystem::is_directory(a->dir))
        throw InputError::File(a->dir, 0, "not a folder (give a main-job folder such as out/ or a study folder)");
      const std::string script = ReportScript();
      if (!std::filesystem::exists(script))
        throw std::runtime_error("report script not found: " + script + " (set DEMCAL_REPORT_SCRIPT)");
      std::vector<std::string> args = {"/usr/bin/python3", script, a->dir};
      if (!a->out.empty()) args.insert(args.end(), {"--out", a->out});
      if (!a->title.empty()) args.insert(args.end(), {"--title", a->title});
      if (common.json) args.push_back("--json");
      std::vector<char*> argv;
      for (auto& s : args) argv.push_back(s.data());
      argv.push_back(nullptr);
      pid_t pid = 0;
      if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0)
        throw std::runtime_error("cannot run /usr/bin/python3 (install python3-matplotlib: scripts/install_deps.sh)");
      int status = 0;
      if (waitpid(pid, &status, 0) < 0) throw std::runtime_error("waitpid failed for the report script");
      if (WIFEXITED(status)) return WEXITSTATUS(status);
      std::fprintf(stderr, "demcal report: the report script ended by signal %d\n", WTERMSIG(status));
      return 1;
    };
  });
}

}  // namespace demcal::app
