#pragma once
// A virtual X display for the GUI tests: Debian's Xvfb on a free display number, which Xvfb
// picks itself and reports through -displayfd once it accepts clients (no guessing, no sleeps).
// Stopped (by its own pid) when the object goes.

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace evtr::test {

/// One Xvfb server, started by this test. `display()` is empty when it could not start, and
/// `why()` says why (Xvfb not installed, or it failed).
class Xvfb {
 public:
  Xvfb() {
    const char* candidates[] = {"/usr/bin/Xvfb", "/usr/local/bin/Xvfb"};
    std::string bin;
    for (const char* c : candidates)
      if (::access(c, X_OK) == 0) bin = c;
    if (bin.empty()) {
      why_ = "Xvfb is not installed (Debian's xvfb: scripts/setup installs it)";
      return;
    }
    int fds[2];
    if (::pipe(fds) != 0) {
      why_ = "pipe failed";
      return;
    }
    pid_ = ::fork();
    if (pid_ == 0) {
      ::close(fds[0]);
      const std::string fd = std::to_string(fds[1]);
      ::execl(bin.c_str(), "Xvfb", "-displayfd", fd.c_str(), "-screen", "0", "1600x1000x24", "-nolisten", "tcp", "-noreset",
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(fds[1]);
    // Xvfb writes the display number and a newline when it is ready; at most 15 s.
    std::string got;
    pollfd p{fds[0], POLLIN, 0};
    for (int guard = 0; guard < 1000 && got.find('\n') == std::string::npos; ++guard) {
      if (::poll(&p, 1, 15000) <= 0) break;
      char buf[32];
      const ssize_t n = ::read(fds[0], buf, sizeof buf);
      if (n <= 0) break;
      got.append(buf, static_cast<std::size_t>(n));
    }
    ::close(fds[0]);
    if (got.find('\n') == std::string::npos) {
      why_ = "Xvfb did not start";
      stop();
      return;
    }
    display_ = ":" + got.substr(0, got.find('\n'));
  }
  ~Xvfb() { stop(); }
  Xvfb(const Xvfb&) = delete;
  Xvfb& operator=(const Xvfb&) = delete;

  /// ":N", or empty when there is no server.
  const std::string& display() const noexcept { return display_; }
  /// Why there is no server.
  const std::string& why() const noexcept { return why_; }

 private:
  void stop() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
      pid_ = -1;
    }
  }
  pid_t pid_ = -1;
  std::string display_;
  std::string why_;
};

}  // namespace evtr::test
