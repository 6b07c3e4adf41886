// Wall-clock timers for "where does the time go" reports (per stage, per loss term).
#pragma once

#include <chrono>
#include <map>
#include <string>

namespace atu {

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void reset() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

// Accumulates seconds and call counts under names; not thread-safe (one per stage).
class TimingTable {
 public:
  void add(const std::string& name, double seconds, long calls = 1) {
    auto& entry = entries_[name];
    entry.seconds += seconds;
    entry.calls += calls;
  }
  struct Entry {
    double seconds = 0.0;
    long calls = 0;
  };
  const std::map<std::string, Entry>& entries() const { return entries_; }
  std::string report() const;  // one line per name, sorted by time

 private:
  std::map<std::string, Entry> entries_;
};

// Adds the lifetime of the scope to table[name].
class ScopedTimer {
 public:
  ScopedTimer(TimingTable& table, std::string name) : table_(table), name_(std::move(name)) {}
  ~ScopedTimer() { table_.add(name_, watch_.seconds()); }

 private:
  TimingTable& table_;
  std::string name_;
  Stopwatch watch_;
};

}  // namespace atu
