// THE crash test: a child process writes a map node by node and is killed with SIGKILL at chosen
// and at free-running points; the map left behind must load exactly the nodes completed before the
// kill, and validate_map() must call it incomplete, not corrupt.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include "evtr/map/map_store.hpp"
#include "map_test_util.hpp"
#include "run_cli.hpp"

namespace evtr::test {
namespace {

namespace fs = std::filesystem;

constexpr std::uint32_t kNodes = 40;

// One progress record the child sends through the pipe.
struct Progress {
  std::uint32_t id;
  std::uint8_t step;  // AppendStep
};

// Writes the map in the child. When (stop_id, stop_step) is reached the child reports it and
// waits to be killed, so the parent kills it at exactly that point; otherwise it runs freely.
[[noreturn]] void child(const fs::path& dir, int fd, long stop_id, AppendStep stop_step) {
  MapWriterOptions o;
  o.on_step = [&](std::uint32_t id, AppendStep step) {
    const Progress p{id, static_cast<std::uint8_t>(step)};
    if (::write(fd, &p, sizeof p) != static_cast<ssize_t>(sizeof p)) ::_exit(3);
    if (static_cast<long>(id) == stop_id && step == stop_step)
      for (;;) ::pause();
  };
  auto w = MapWriter::create(dir, small_parameters(), o);
  if (!w) ::_exit(2);
  for (std::uint32_t i = 0; i < kNodes; ++i)
    if (!w->append(test_node(i), random_frame(64, 36, i).view())) ::_exit(2);
  ::_exit(w->finish() ? 0 : 2);
}

// Runs a child that is killed once `kill_after` progress records arrived; returns the number of
// nodes it reported complete (line_synced) before it died, and the step records seen.
struct Outcome {
  std::uint32_t completed = 0;       // line_synced records received
  std::uint32_t records = 0;         // all records received
  bool exited = false;               // the child finished before the kill
};

Outcome run_child(const fs::path& dir, long stop_id, AppendStep stop_step, std::uint32_t kill_after) {
  int fds[2];
  EXPECT_EQ(::pipe(fds), 0);
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    child(dir, fds[1], stop_id, stop_step);
  }
  ::close(fds[1]);
  Outcome out;
  Progress p{};
  bool killed = false;
  while (::read(fds[0], &p, sizeof p) == static_cast<ssize_t>(sizeof p)) {
    ++out.records;
    if (p.step == static_cast<std::uint8_t>(AppendStep::line_synced)) ++out.completed;
    if (!killed && out.records >= kill_after) {
      ::kill(pid, SIGKILL);
      killed = true;
    }
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ::close(fds[0]);
  out.exited = WIFEXITED(status);
  return out;
}

void expect_nodes(const fs::path& dir, std::uint32_t n) {
  const MapReport r = validate_map(dir);
  std::string issues;
  for (const auto& i : r.issues) issues += i.to_string() + "\n";
  EXPECT_EQ(r.errors(), 0u) << issues;
  EXPECT_FALSE(r.complete);
  bool incomplete = false;
  for (const auto& i : r.issues) incomplete |= i.message.find("incomplete teach") != std::string::npos;
  EXPECT_TRUE(incomplete) << issues;
  auto m = load_map(dir);
  ASSERT_TRUE(m) << m.error().message;
  ASSERT_EQ(m->nodes.size(), n) << issues;
  for (std::uint32_t i = 0; i < n; ++i) {
    expect_same_node(m->nodes[i], test_node(i));
    EXPECT_EQ(m->frames[i].data, random_frame(64, 36, i).data) << i;
  }
}

TEST(MapCrash, KilledAtEveryStepOfANode) {
  // Stopped exactly at each step of the append protocol, for several seeded node ids.
  std::mt19937 rng(20261213);
  for (int seed = 0; seed < 3; ++seed) {
    const auto id = static_cast<std::uint32_t>(std::uniform_int_distribution<int>(0, kNodes - 1)(rng));
    for (AppendStep step : {AppendStep::begin, AppendStep::frame_temp, AppendStep::frame_renamed, AppendStep::line_synced}) {
      SCOPED_TRACE("node " + std::to_string(id) + " step " + std::to_string(static_cast<int>(step)));
      TempDir tmp;
      const fs::path dir = tmp / "map";
      const Outcome o = run_child(dir, id, step, 4 * id + static_cast<std::uint32_t>(step) + 1);
      ASSERT_FALSE(o.exited);
      const std::uint32_t expected = id + (step == AppendStep::line_synced ? 1 : 0);
      EXPECT_EQ(o.completed, expected);
      expect_nodes(dir, expected);
      if (step == AppendStep::frame_temp) {
        EXPECT_TRUE(fs::exists(dir / (frame_file_name(id) + ".partial")));
      }
      if (step == AppendStep::frame_renamed) {
        EXPECT_TRUE(fs::exists(dir / frame_file_name(id)));
      }
    }
  }
}

TEST(MapCrash, KilledWhileRunningFreely) {
  // SIGKILL sent while the child keeps writing: it lands anywhere in the following steps (inside
  // the PNG encoder, between write and fsync, ...). The map must hold the nodes reported complete
  // before the kill, or at most the one more whose line was synced before its report arrived.
  for (std::uint32_t seed = 1; seed <= 8; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    const auto kill_after = static_cast<std::uint32_t>(std::uniform_int_distribution<int>(1, 4 * kNodes - 8)(rng));
    TempDir tmp;
    const fs::path dir = tmp / "map";
    const Outcome o = run_child(dir, -1, AppendStep::begin, kill_after);
    if (o.exited) continue;  // finished before the signal: nothing to check here
    auto m = load_map(dir);
    ASSERT_TRUE(m) << m.error().message;
    const auto n = static_cast<std::uint32_t>(m->nodes.size());
    EXPECT_GE(n, kill_after / 4);  // reported complete before the kill was sent
    EXPECT_LE(n, o.completed + 1);
    expect_nodes(dir, n);
  }
}

TEST(MapCrash, FinishedMapIsCompleteAndClean) {
  TempDir tmp;
  const Outcome o = run_child(tmp / "map", -1, AppendStep::begin, 1'000'000);
  ASSERT_TRUE(o.exited);
  EXPECT_EQ(o.completed, kNodes);
  const MapReport r = validate_map(tmp / "map");
  EXPECT_TRUE(r.issues.empty());
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.nodes, kNodes);
}

}  // namespace
}  // namespace evtr::test
