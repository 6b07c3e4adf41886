// Progress with ETA for long stages: a redrawn bar when stderr is a terminal, a log line every
// 10% otherwise (CI logs, pipes), nothing when logging is quiet.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace atu {

class Progress {
 public:
  Progress(std::string label, int64_t total);
  ~Progress();
  void advance(int64_t steps = 1);
  void set(int64_t done);
  // Extra text shown after the bar (a loss value, a frame name).
  void set_status(std::string status) { status_ = std::move(status); }
  void finish();

 private:
  void draw(bool force);

  std::string label_;
  std::string status_;
  int64_t total_;
  int64_t done_ = 0;
  int last_decile_ = -1;
  bool tty_;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

// "1:05" / "12:01:05" for a number of seconds.
std::string format_duration(double seconds);

}  // namespace atu
