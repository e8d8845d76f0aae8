#include "driver/run/stop.hpp"

#include <csignal>

#include <atomic>

namespace jamdem {

namespace {

std::atomic<int> g_stop{0};
static_assert(std::atomic<int>::is_always_lock_free, "the handler may only touch a lock-free atomic");

extern "C" void on_stop_signal(int sig) {
  g_stop.store(sig, std::memory_order_relaxed);
  std::signal(SIGINT, SIG_DFL);  // a second signal ends the process at once
  std::signal(SIGTERM, SIG_DFL);
}

const char* name_of(int sig) { return sig == SIGTERM ? "SIGTERM" : sig == SIGINT ? "SIGINT" : "a signal"; }

}  // namespace

void install_stop_handlers() {
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
}

int stop_signal() { return g_stop.load(std::memory_order_relaxed); }

void request_stop(int sig) { g_stop.store(sig, std::memory_order_relaxed); }

Interrupted::Interrupted(int sig)
    : Error(std::string("interrupted by ") + name_of(sig), sig == SIGTERM ? Exit::Terminated : Exit::Interrupted),
      sig_(sig) {}

const char* Interrupted::signal_name() const { return name_of(sig_); }

}  // namespace jamdem
