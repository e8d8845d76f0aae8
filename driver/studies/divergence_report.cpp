// The words of a found (or not found) divergence: what `jamdem_divergence` and the tests
// print, a real value with its bits beside it so that a difference in the last place shows.
#include <algorithm>
#include <cinttypes>
#include <cstdio>

#include "driver/studies/divergence.hpp"
#include "kernels/state_hash.hpp"

namespace jamdem {

namespace {

std::string real_text(double v, std::uint64_t bits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g  0x%016" PRIx64, v, bits);
  return buf;
}

}  // namespace

std::string format_divergence(const Divergence& d) {
  std::string out;
  char buf[256];
  std::snprintf(buf, sizeof buf, "a = %s, b = %s; %zu particles, %s, kernel %s; compared %s\n", d.a.label().c_str(),
                d.b.label().c_str(), d.particles, d.integrator.c_str(), d.kernel.c_str(),
                d.every_phase ? "after every phase of every step" : "at the end of every step");
  out += buf;
  if (!d.found) {
    std::snprintf(buf, sizeof buf, "no divergence in %" PRIu64 " steps\n", d.steps_done);
    out += buf;
  } else {
    const Difference& f = d.first();
    std::snprintf(buf, sizeof buf,
                  "first divergence at step %" PRIu64 " (System::step %" PRIu64 " -> %" PRIu64
                  "), after phase %s: %s, field %s\n",
                  d.step, d.system_step, d.system_step + 1, d.phase.c_str(), f.where.c_str(), f.field.c_str());
    out += buf;
    const std::size_t w = std::max(d.a.label().size(), d.b.label().size());
    auto value = [&](const Difference& x, bool first) {
      if (x.real) return real_text(first ? x.a : x.b, first ? x.a_bits : x.b_bits);
      return std::to_string(first ? x.a_bits : x.b_bits);
    };
    std::snprintf(buf, sizeof buf, "  a %-*s  %s\n", static_cast<int>(w), d.a.label().c_str(), value(f, true).c_str());
    out += buf;
    std::snprintf(buf, sizeof buf, "  b %-*s  %s\n", static_cast<int>(w), d.b.label().c_str(), value(f, false).c_str());
    out += buf;
    if (d.count == 1) {
      out += "  no other value differs at this phase\n";
    } else {
      std::snprintf(buf, sizeof buf, "  %zu values differ at this phase; the first %zu:\n", d.count, d.listed.size());
      out += buf;
      for (const auto& x : d.listed) {
        std::snprintf(buf, sizeof buf, "    %-10s %-24s a %s   b %s\n", x.field.c_str(), x.where.c_str(),
                      value(x, true).c_str(), value(x, false).c_str());
        out += buf;
      }
    }
  }
  std::snprintf(buf, sizeof buf, "state_hash after %" PRIu64 " steps: a %s, b %s%s\n", d.steps_done,
                hash_hex(d.hash_a).c_str(), hash_hex(d.hash_b).c_str(),
                d.found && d.hash_a == d.hash_b ? " (the hash leaves out forces and the Adams history)" : "");
  out += buf;
  return out;
}

}  // namespace jamdem
