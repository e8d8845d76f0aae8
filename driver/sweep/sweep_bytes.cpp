// A task's result as bytes (the MPI messages between ranks, driver/sweep/sweep_mpi.cpp):
// every column of the one table of result columns, then its strings and rows; both ends
// are the same binary, so the layout needs no version.
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include "driver/sweep/sweep.hpp"
#include "driver/sweep/sweep_internal.hpp"

namespace jamdem {

using namespace sweep_detail;

namespace {

struct Out {
  std::string b;
  template <class T>
  void pod(T x) {
    b.append(reinterpret_cast<const char*>(&x), sizeof x);
  }
  void str(const std::string& s) {
    pod<std::uint64_t>(s.size());
    b += s;
  }
};

struct In {
  const std::string& b;
  std::size_t at = 0;
  template <class T>
  T pod() {
    if (at + sizeof(T) > b.size()) throw std::runtime_error("a task result message is cut short");
    T x;
    std::memcpy(&x, b.data() + at, sizeof x);
    at += sizeof x;
    return x;
  }
  std::string str() {
    const auto n = pod<std::uint64_t>();
    if (at + n > b.size()) throw std::runtime_error("a task result message is cut short");
    std::string s = b.substr(at, n);
    at += n;
    return s;
  }
};

template <class Row>
void out_row(Out& o, const Row& r) {
  for (const auto& c : columns<Row>()) {
    if (c.integral)
      o.pod(c.integer(r));
    else
      o.pod(c.real(r));
  }
}
template <class Row>
void in_row(In& in, Row& r) {
  for (const auto& c : columns<Row>()) {
    if (c.integral)
      c.integer(r) = in.pod<std::int64_t>();
    else
      c.real(r) = in.pod<double>();
  }
}

}  // namespace

std::string serialize_task(std::size_t index, const TaskResult& r) {
  Out o;
  o.pod<std::uint32_t>(0x4a535732);  // "JSW2"
  o.pod<std::uint64_t>(index);
  o.pod<std::int32_t>(static_cast<std::int32_t>(r.status));
  o.str(r.message);
  o.str(r.state_hash);
  o.str(r.worker);
  o.pod(r.wall_seconds);
  o.pod(r.thread_cpu_seconds);
  o.pod(r.threads);
  o.pod(r.resumes);
  o.pod(r.resumed_from);
  o.pod(r.checkpoints);
  out_row(o, r);
  o.pod<std::uint64_t>(r.curve.size());
  for (const auto& c : r.curve) out_row(o, c);
  o.pod<std::uint64_t>(r.biaxial.size());
  for (const auto& b : r.biaxial) out_row(o, b);
  return o.b;
}

std::size_t deserialize_task(const std::string& bytes, TaskResult& r) {
  In in{bytes};
  if (in.pod<std::uint32_t>() != 0x4a535732) throw std::runtime_error("not a task result message");
  const auto index = in.pod<std::uint64_t>();
  r = TaskResult{};
  r.status = static_cast<TaskStatus>(in.pod<std::int32_t>());
  r.message = in.str();
  r.state_hash = in.str();
  r.worker = in.str();
  r.wall_seconds = in.pod<double>();
  r.thread_cpu_seconds = in.pod<double>();
  r.threads = in.pod<std::int64_t>();
  r.resumes = in.pod<std::int64_t>();
  r.resumed_from = in.pod<std::int64_t>();
  r.checkpoints = in.pod<std::int64_t>();
  in_row(in, r);
  r.curve.resize(in.pod<std::uint64_t>());
  for (auto& c : r.curve) in_row(in, c);
  r.biaxial.resize(in.pod<std::uint64_t>());
  for (auto& b : r.biaxial) in_row(in, b);
  if (in.at != bytes.size()) throw std::runtime_error("a task result message has trailing bytes");
  return static_cast<std::size_t>(index);
}

}  // namespace jamdem
