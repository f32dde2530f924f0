#pragma once
// Runs the evtr binary as a user would and captures its exit code, stdout and stderr.

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "temp_dir.hpp"

namespace evtr::test {

/// What one run of the CLI produced.
struct CliResult {
  int exit_code = -1;  ///< process exit status (-1 if it did not exit normally)
  std::string out;     ///< stdout
  std::string err;     ///< stderr
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Runs a /bin/sh command line with stdin closed, capturing its exit code, stdout and stderr.
inline CliResult run_command(const std::string& command) {
  TempDir dir;
  const auto out = dir / "out", err = dir / "err";
  const std::string cmd = command + " </dev/null >'" + out.string() + "' 2>'" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

/// Runs `evtr <args>` (args are passed to /bin/sh as written) with stdin closed.
inline CliResult run_cli(const std::string& args) { return run_command(std::string("'") + EVTR_CLI + "' " + args); }

}  // namespace evtr::test
