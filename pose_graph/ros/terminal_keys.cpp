#include "terminal_keys.h"

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <utility>

namespace vins::pose_graph::ros_node {

TerminalKeys::TerminalKeys(std::function<void(char)> on_key) : on_key_(std::move(on_key)) {
  if (isatty(STDIN_FILENO) == 1) thread_ = std::thread([this] { run(); });
}

TerminalKeys::~TerminalKeys() { stop(); }

void TerminalKeys::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void TerminalKeys::run() {
  constexpr int kPollMs = 100;
  char buffer[64];
  while (!stop_) {
    pollfd fd{STDIN_FILENO, POLLIN, 0};
    const int ready = poll(&fd, 1, kPollMs);
    if (ready < 0 && errno == EINTR) continue;
    if (ready < 0 || (fd.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) return;
    if (ready == 0) continue;
    const ssize_t n = read(STDIN_FILENO, buffer, sizeof(buffer));
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n <= 0) return;  // end of input
    for (ssize_t i = 0; i < n && !stop_; ++i) on_key_(buffer[i]);
  }
}

}  // namespace vins::pose_graph::ros_node
