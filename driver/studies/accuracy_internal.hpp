#pragma once
// What the files of `jamdem accuracy` share (accuracy.cpp, accuracy_common.cpp,
// accuracy_collisions.cpp, accuracy_packings.cpp): the methods and dt grid every problem
// runs over, the stepping and timing of a study run, the result table, and the three
// problems themselves.
#include <cstdint>
#include <filesystem>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

#include "driver/studies/accuracy.hpp"

namespace jamdem {
class Backend;  // backends/backend.hpp
}

namespace jamdem::accuracy_study {

inline constexpr double kPaperDt = 0.022;
// The trajectory horizon T: the last sample time at which a 1e-13 displacement of every disk
// has grown at most this much (bench/plot_accuracy.py draws the same limit).
inline constexpr double kHorizonAmplification = 10;
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The run time of a study run: the CPU time of this (the only) thread, which is what the
// wall time is on an idle core; on a shared machine the wall time also counts the waits.
double thread_seconds();

std::string num(double x, int prec = 6);

// verlet, then adams-1 .. adams-kMaxAdamsOrder: the rows of every table.
std::vector<Method> all_methods();

// Sets the integrator of s (its history restarts; u^t and the neighbour list are kept).
void set_method(System& s, const Method& m, double dt);

// Steps s, checking the guards every 50 steps; false when one fails (the run blew up).
bool advance(System& s, Backend& b, std::uint64_t steps);

// The critical dt of each method for the paper's scene, as `jamdem check` computes and
// `jamdem run` enforces it (isolated contacts and the dense-packing collective modes).
double paper_limit(const Method& m);

// dt grid: kPaperDt * 2^k for k in [k_lo, k_hi], plus 0.9 and 1.1 times the limit.
struct DtPoint {
  double dt;
  std::string label;  // "dt0*2^-3", "0.9 limit", ...
};
std::vector<DtPoint> dt_grid(int k_lo, int k_hi, double limit);

// One problem's results: written as CSV and as a markdown table under its title.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  void write(const std::filesystem::path& csv, std::ostream& md, const std::string& title) const;
};

// The three problems of docs/accuracy.md; each writes its CSV into opt.out, its text and
// table into md and its progress into log.
Table study_collisions(const AccuracyOptions& opt, std::ostream& md, std::ostream& log);  // (a)
Table study_trajectory(const AccuracyOptions& opt, std::ostream& md, std::ostream& log);  // (b)
Table study_pressure(const AccuracyOptions& opt, std::ostream& md, std::ostream& log);    // (c)

}  // namespace jamdem::accuracy_study
