// Submitting a job: a fresh job id, the job's wire request (job_request) and
// its size on the wire (wire_bytes), the choice of server (named, or the least
// loaded, servers.cpp) and the checked write. Calls dds/ (write_checked) and
// wire/ (to_wire).
#include "wire/text.h"
#include "client.h"
#include "client_internal.h"

#include <array>
#include <random>
#include <stdexcept>

#include "dds/dds_support.h"
#include "wire/convert.h"

namespace ase {

using Clock = std::chrono::steady_clock;
using client_detail::check_id_length;
using client_detail::trace;

std::string new_job_id() {
  // A random (version 4) UUID: 122 random bits from the kernel's generator
  // (std::random_device reads /dev/urandom here), independent of the PID, so
  // ids never collide in practice (birthday bound ~ 2^61 ids).
  std::random_device rd;
  std::array<unsigned char, 16> b;
  for (size_t i = 0; i < b.size(); i += 4) {
    const uint32_t v = rd();
    for (size_t k = 0; k < 4; ++k) b[i + k] = static_cast<unsigned char>(v >> (8 * k));
  }
  b[6] = static_cast<unsigned char>((b[6] & 0x0f) | 0x40);  // version 4
  b[8] = static_cast<unsigned char>((b[8] & 0x3f) | 0x80);  // RFC 4122 variant
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (size_t i = 0; i < b.size(); ++i) {
    if (i == 4 || i == 6 || i == 8 || i == 10) out += '-';
    out += hex[b[i] >> 4];
    out += hex[b[i] & 15];
  }
  return out;
}

uint64_t wire_bytes(const StateSpace& sys) {
  return 1024 + 8 * uint64_t(sys.A.size() + sys.B.size() + sys.C.size() + sys.D.size()) + 4 * uint64_t(sys.n());
}

uint64_t wire_bytes(const SparseDescriptorModel& model) {
  // Triplets: two 4-byte indices and a double per nonzero.
  return 1024 + 16 * uint64_t(model.A.nonZeros() + model.E.nonZeros()) +
         8 * uint64_t(model.B.size() + model.C.size() + model.D.size()) + 4 * uint64_t(model.n());
}

uint64_t wire_bytes(const AseModel& model) {
  return ase_wire::AseModelData::getCdrSerializedSize(wire::to_wire(model));
}

uint64_t wire_bytes(const JobSpec& spec) {
  uint64_t bytes = 64 * 1024;  // ids, parameters, alphas
  if (spec.model) bytes += wire_bytes(*spec.model);
  if (spec.sparse) bytes += wire_bytes(*spec.sparse);
  if (spec.ase) bytes += wire_bytes(*spec.ase);
  return bytes;
}

ase_wire::JobRequest job_request(const JobSpec& spec, const std::string& job_id, const std::string& client_id,
                                 const std::string& target) {
  ase_wire::JobRequest r;
  r.job_id(job_id);
  r.client_id(client_id);
  r.target_server(target);
  r.kind(spec.kind);
  check_id_length("model id", spec.model_id);
  check_id_length("target server", target);
  r.model_id(spec.model_id);
  if (spec.model && spec.sparse) throw std::invalid_argument("submit: give a dense or a sparse model, not both");
  r.has_inline_model(spec.model.has_value() || spec.sparse.has_value());
  if (spec.model) r.inline_model(wire::to_wire(*spec.model));
  if (spec.sparse) r.inline_model(wire::to_wire(*spec.sparse));
  r.has_inline_ase(spec.ase.has_value());
  if (spec.ase) r.inline_ase(wire::to_wire(*spec.ase));
  r.analyze(wire::to_wire(spec.analyze));
  r.synthesize(wire::to_wire(spec.synthesize));
  r.study(wire::to_wire(spec.study));
  r.reduce(wire::to_wire(spec.reduce));
  r.sweep(wire::to_wire(spec.sweep));
  r.time_limit_s(spec.time_limit_s);
  return r;
}

std::string Client::submit(const JobSpec& spec, std::chrono::milliseconds server_timeout) {
  require_writer("submit");
  std::string target = options_.server;
  if (!target.empty()) {
    // A named server must be live: a request addressed to a dead one would
    // wait unanswered (no other server takes it).
    std::unique_lock<std::mutex> lock(mu_);
    auto live = [&] {
      const auto it = servers_.find(target);
      return it != servers_.end() && Clock::now() - it->second.second < std::chrono::seconds(5);
    };
    if (!cv_.wait_for(lock, server_timeout, live)) {
      std::string names;
      for (const auto& [id, entry] : servers_)
        if (Clock::now() - entry.second < std::chrono::seconds(5)) names += (names.empty() ? "" : ", ") + id;
      throw std::runtime_error("target server '" + target + "' is not live on domain " +
                               std::to_string(options_.domain) + " (live servers: " +
                               (names.empty() ? "none" : names) + ")");
    }
  } else {
    // The least loaded live server that runs this kind of job.
    std::unique_lock<std::mutex> lock(mu_);
    const std::string kind = wire::to_string(spec.kind);
    auto pick = [&] { return least_loaded_locked(kind, ""); };
    cv_.wait_for(lock, server_timeout, [&] { return !pick().empty(); });
    if (!pick().empty()) {
      // Several servers answer a newcomer within a few ms of each other
      // (tens of ms when one of them saturates this 2-core machine): choose
      // once every server discovered has announced its load, waiting at most
      // 100 ms for the others after the first. One server: no wait.
      cv_.wait_for(lock, std::chrono::milliseconds(100),
                   [&] { return live_servers_locked().size() >= server_participants_.size(); });
    }
    target = pick();
    ++counter_;
    if (!target.empty()) {
      const std::string what = "chose server " + target + " (load " +
                               std::to_string(servers_[target].first.load()) + "; " +
                               std::to_string(live_servers_locked().size()) + " of " +
                               std::to_string(server_participants_.size()) + " discovered servers announced)";
      trace(what.c_str());
    }
    if (target.empty()) {
      throw std::runtime_error("no asered server for '" + kind + "' jobs answered within " +
                               std::to_string(server_timeout.count() / 1000.0) +
                               " s on domain " + std::to_string(options_.domain) +
                               " (is one running? see `asered --help`)");
    }
  }
  const std::string job_id = new_job_id();
  ase_wire::JobRequest r = job_request(spec, job_id, options_.client_id, target);
  {
    std::lock_guard<std::mutex> lock(mu_);
    job_server_[job_id] = target;
    if (options_.failover) submitted_[job_id] = r;
  }
  if (!dds::write_checked(request_writer_, &r, "submit " + job_id, dds::WriteImportance::kMustArrive)) {
    throw std::runtime_error("submit: the DDS write of job " + job_id + " failed");
  }
  trace("job request written");
  return job_id;
}

}  // namespace ase
