#pragma once
/// @file
/// @brief The original's keyboard in the pose graph's terminal: a reader of standard input, started
/// only when standard input is a terminal, that hands each key to a callback.

#include <atomic>
#include <functional>
#include <thread>

namespace vins::pose_graph::ros_node {

/// @brief Reads standard input in a thread of its own when it is a terminal (isatty), calling
/// @p on_key for every character typed (in canonical mode a line arrives after Enter, as in the
/// original: `s` + Enter). Without a terminal, no thread is started. The thread waits with poll()
/// in steps of 100 ms, so stop() (and the destructor) return promptly; end of input ends it too.
class TerminalKeys {
 public:
  explicit TerminalKeys(std::function<void(char)> on_key);
  ~TerminalKeys();
  TerminalKeys(const TerminalKeys&) = delete;
  TerminalKeys& operator=(const TerminalKeys&) = delete;

  /// @brief True when a reader thread was started (standard input is a terminal).
  bool active() const { return thread_.joinable(); }
  /// @brief Stops and joins the reader. Idempotent.
  void stop();

 private:
  void run();

  std::function<void(char)> on_key_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace vins::pose_graph::ros_node
