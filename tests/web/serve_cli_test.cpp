// `evtr serve` as a user runs it: refused on a non-loopback bind without a token; otherwise it
// prints the URL and the generated token first, serves the API and the page's files, and stops
// cleanly on Ctrl-C.

#include <signal.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "run_cli.hpp"
#include "temp_dir.hpp"

// Last: <httplib.h> brings <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string read_line(FILE* f) {
  char buf[512] = {};
  if (std::fgets(buf, sizeof buf, f) == nullptr) return {};
  std::string s = buf;
  if (!s.empty() && s.back() == '\n') s.pop_back();
  return s;
}

TEST(ServeCli, ANonLoopbackBindWithoutATokenIsRefused) {
  evtr::test::TempDir dir;
  const auto r = evtr::test::run_command("env -u EVTR_TOKEN '" + std::string(EVTR_CLI) + "' serve --sim smoke --bind 0.0.0.0 --maps '" +
                                         (dir / "maps").string() + "' --runs '" + (dir / "runs").string() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "evtr: error: --bind 0.0.0.0 is not a loopback address: give a token (--token-file, EVTR_TOKEN or --token)\n");
  EXPECT_TRUE(r.out.empty());
  EXPECT_FALSE(fs::exists(dir / "maps")) << "a refused start touched the maps folder";
}

TEST(ServeCli, ABadTokenFileIsRefusedNamingIt) {
  evtr::test::TempDir dir;
  const auto r = evtr::test::run_cli("serve --sim smoke --token-file '" + (dir / "absent").string() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--token-file " + (dir / "absent").string() + ": not a readable file"), std::string::npos) << r.err;
}

TEST(ServeCli, ServesUntilInterrupted) {
  evtr::test::TempDir dir;
  const std::string cmd = "sh -c 'echo $$; exec env -u EVTR_TOKEN \"" + std::string(EVTR_CLI) + "\" serve --sim smoke --port 0 --maps \"" +
                          (dir / "maps").string() + "\" --runs \"" + (dir / "runs").string() + "\" 2>\"" + (dir / "err").string() +
                          "\"' </dev/null";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  const pid_t pid = static_cast<pid_t>(std::stol(read_line(p)));
  const std::string first = read_line(p);
  // "evtr serve: http://127.0.0.1:PORT/ token <32 hex digits>"
  const std::string prefix = "evtr serve: http://127.0.0.1:";
  ASSERT_EQ(first.rfind(prefix, 0), 0u) << first << "\n" << evtr::test::slurp(dir / "err");
  const int port = std::stoi(first.substr(prefix.size()));
  const auto at = first.find("/ token ");
  ASSERT_NE(at, std::string::npos) << first;
  const std::string token = first.substr(at + 8);
  EXPECT_EQ(token.size(), 32u) << first;
  // Then the URL that hands the token to the page in its fragment.
  EXPECT_EQ(read_line(p), "  open http://127.0.0.1:" + std::to_string(port) + "/#token=" + token);

  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(10, 0);
  auto status = c.Get("/api/status");
  ASSERT_TRUE(status);
  EXPECT_EQ(status->status, 200);
  EXPECT_EQ(json::parse(status->body)["state"], "idle");
  EXPECT_EQ(c.Post("/api/commands/estop", "", "application/json")->status, 401);
  auto estop = c.Post("/api/commands/estop", {{"Authorization", "Bearer " + token}}, "", "application/json");
  ASSERT_TRUE(estop);
  EXPECT_EQ(estop->status, 202) << estop->body;
  auto uplot = c.Get("/vendor/uPlot.iife.min.js");
  ASSERT_TRUE(uplot);
  EXPECT_EQ(uplot->status, 200) << "the binary finds the page's files in the build tree";
  EXPECT_TRUE(fs::is_directory(dir / "maps"));

  ASSERT_EQ(::kill(pid, SIGINT), 0);
  EXPECT_EQ(read_line(p), "evtr serve: stopped");
  const int rc = ::pclose(p);
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << rc;
}

}  // namespace
