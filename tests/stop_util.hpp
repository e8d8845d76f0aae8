#pragma once
// Stops a run right after its n-th checkpoint, as if it had been killed there: a stop
// request (driver/run/stop.hpp) made by the checkpoint listener, which the run's step loop
// takes before its next step (exit status 130; a sweep records the task as pending). The
// listener and any stop request left over are withdrawn when this goes out of scope.
#include <atomic>
#include <csignal>
#include <cstdint>
#include <string>

#include "driver/output/checkpoint.hpp"
#include "driver/run/stop.hpp"

namespace jamdem::test {

class StopAfterCheckpoints {
 public:
  explicit StopAfterCheckpoints(int n) : left_(n) {
    set_checkpoint_listener([this](const std::string&, std::uint64_t) {
      if (--left_ == 0) request_stop(SIGINT);  // from whichever thread wrote it
    });
  }
  ~StopAfterCheckpoints() {
    set_checkpoint_listener({});
    request_stop(0);
  }
  StopAfterCheckpoints(const StopAfterCheckpoints&) = delete;
  StopAfterCheckpoints& operator=(const StopAfterCheckpoints&) = delete;

 private:
  std::atomic<int> left_;
};

}  // namespace jamdem::test
