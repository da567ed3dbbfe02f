// asered::Client (asered/client.h): the installed client library, a pimpl
// over ase::Client (DDS) and the job commands' option definitions
// (cli/job_options.h), so that a job submitted from C++ is the job the same
// words give on the command line.
#include "asered/client.h"

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <atomic>
#include <exception>
#include <filesystem>
#include <utility>

#include "cli/job_options.h"
#include "client.h"
#include "reduction_server.h"
#include "io/json.h"
#include "wire/text.h"

namespace asered {

namespace {

JobState state_of(ase_wire::JobState s) {
  switch (s) {
    case ase_wire::JOB_QUEUED: return JobState::kQueued;
    case ase_wire::JOB_RUNNING: return JobState::kRunning;
    case ase_wire::JOB_SUCCEEDED: return JobState::kSucceeded;
    case ase_wire::JOB_FAILED: return JobState::kFailed;
    case ase_wire::JOB_CANCELLED: return JobState::kCancelled;
    case ase_wire::JOB_REJECTED: return JobState::kRejected;
  }
  return JobState::kFailed;
}

JobStatus status_of(const ase_wire::JobStatus& s) {
  JobStatus out;
  out.job_id = ase::wire::text(s.job_id());
  out.server_id = ase::wire::text(s.server_id());
  out.state = state_of(s.state());
  out.progress = s.progress();
  out.stage = ase::wire::text(s.stage());
  out.message = ase::wire::text(s.message());
  return out;
}

Result result_of(const ase::JobOutcome& o) {
  Result r;
  r.job_id = o.job_id;
  r.server_id = o.server_id;
  r.state = state_of(o.state);
  r.message = o.message;
  r.document = o.document;
  r.server_lost = o.server_lost;
  return r;
}

// Runs `f`, reporting every failure as asered::Error with its message.
template <class F>
auto translated(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(e.what());
  }
}

nlohmann::json parsed(const Result& r) {
  if (!r.succeeded()) throw Error("job " + r.job_id + " did not succeed (" + to_string(r.state) + "): no document");
  return translated([&] { return nlohmann::json::parse(r.document); });
}

}  // namespace

std::string to_string(JobState state) {
  switch (state) {
    case JobState::kQueued: return "queued";
    case JobState::kRunning: return "running";
    case JobState::kSucceeded: return "succeeded";
    case JobState::kFailed: return "failed";
    case JobState::kCancelled: return "cancelled";
    case JobState::kRejected: return "rejected";
  }
  return "unknown";
}

// --- Model -------------------------------------------------------------------

struct Model::Impl {
  ase::cli::ModelArgument argument;
};

Model::Model(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
Model::Model(const Model&) = default;
Model& Model::operator=(const Model&) = default;
Model::~Model() = default;

Model Model::file(const std::string& path) {
  return translated([&] {
    if (!std::filesystem::is_regular_file(path)) throw Error("Model::file: " + path + ": no such file");
    auto impl = std::make_shared<Impl>();
    // Read as `publish` reads it: the job's kind is checked at submit().
    impl->argument = ase::cli::read_model_argument("publish", path);
    return Model(std::move(impl));
  });
}

Model Model::state_space(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& C,
                         const Eigen::MatrixXd& D, const std::string& name) {
  return translated([&] {
    auto impl = std::make_shared<Impl>();
    ase::ModelFile file;
    file.sys = ase::make_state_space(A, B, C, D);
    file.sys.name = name;
    file.source = name.empty() ? "matrices" : name;
    impl->argument.model = std::move(file);
    return Model(std::move(impl));
  });
}

Model Model::sparse(const SparseMatrix& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& C,
                    const Eigen::MatrixXd& D, const SparseMatrix& E, const std::string& name) {
  return translated([&] {
    ase::SparseDescriptorModel m;
    m.A = ase::sparse_from_triplets(A.rows, A.cols, A.row, A.col, A.value, "A");
    if (E.rows != 0 || E.cols != 0 || !E.value.empty()) {
      m.E = ase::sparse_from_triplets(E.rows, E.cols, E.row, E.col, E.value, "E");
    }
    m.B = B;
    m.C = C;
    m.D = D;
    m.name = name.empty() ? "sparse matrices" : name;
    m.validate("Model::sparse");
    auto impl = std::make_shared<Impl>();
    impl->argument.sparse = std::move(m);
    return Model(std::move(impl));
  });
}

Model Model::published(const std::string& model_id) {
  if (model_id.empty()) throw Error("Model::published: empty model_id");
  auto impl = std::make_shared<Impl>();
  impl->argument.model_id = model_id;
  return Model(std::move(impl));
}

int Model::states() const {
  const ase::cli::ModelArgument& a = impl_->argument;
  if (a.sparse) return static_cast<int>(a.sparse->A.rows());
  if (a.model) return a.model->sys.n();
  return 0;
}

// --- Result ------------------------------------------------------------------

std::optional<StateSpaceModel> Result::reduced() const {
  const nlohmann::json doc = parsed(*this);
  if (!doc.contains("reduced") || doc["reduced"].is_null()) return std::nullopt;
  return translated([&] {
    const ase::StateSpace s = ase::state_space_from_json(doc["reduced"], "reduced");
    return StateSpaceModel{s.A, s.B, s.C, s.D};
  });
}

std::vector<double> Result::hsv() const {
  const nlohmann::json doc = parsed(*this);
  if (!doc.contains("hsv")) return {};
  return translated([&] { return doc["hsv"].get<std::vector<double>>(); });
}

// --- Client ------------------------------------------------------------------

struct Client::Impl {
  /// The in-process server of an embedded client (cli/session.cpp's
  /// open_session does the same for ase-client --embedded).
  std::unique_ptr<ase::server::ReductionServer> local;
  std::unique_ptr<ase::Client> client;
  std::chrono::milliseconds server_timeout{10000};
  ~Impl() {
    client.reset();  // its participant before the server's
    if (local) local->stop();
  }
};

Client::Client(ClientOptions options) {
  ase::Client::Options o;
  o.domain = options.domain;
  o.profile = options.profile;
  o.client_id = options.client_id;
  o.security = options.security;
  o.server = options.server;
  impl_ = std::make_unique<Impl>();
  impl_->server_timeout = options.server_timeout;
  translated([&] {
    if (options.embedded) {
      ase::server::ServerOptions so;
      // A private loopback domain (200-229) and id per embedded client, so
      // that two in one process do not share a domain under one server id.
      static std::atomic<int> embedded_clients{0};
      const int k = embedded_clients++;
      so.domain = 200 + static_cast<int>((getpid() + k) % 30);
      so.profile = options.profile;
      so.id = "embedded-" + std::to_string(getpid()) + (k > 0 ? "-" + std::to_string(k) : "");
      impl_->local = std::make_unique<ase::server::ReductionServer>(so);
      o.domain = so.domain;
      o.server = so.id;
      o.security.clear();
    }
    impl_->client = std::make_unique<ase::Client>(std::move(o));
    return 0;
  });
}

Client::~Client() = default;

const std::string& Client::client_id() const { return impl_->client->client_id(); }

std::vector<ServerInfo> Client::servers(std::chrono::milliseconds wait) {
  return translated([&] {
    std::vector<ServerInfo> out;
    for (const ase::ServerInfo& s : impl_->client->servers(wait)) {
      ServerInfo i;
      i.id = s.id;
      i.version = s.version;
      i.workers = s.workers;
      i.queue_depth = s.queue_depth;
      i.queue_capacity = s.queue_capacity;
      i.running = s.running;
      i.jobs_done = s.jobs_done;
      i.accepting = s.accepting;
      i.capabilities = s.capabilities;
      out.push_back(std::move(i));
    }
    return out;
  });
}

std::string Client::publish(const Model& model, const std::string& model_id) {
  return translated([&] {
    const ase::cli::ModelArgument& a = model.impl().argument;
    if (a.sparse) return impl_->client->publish_model(*a.sparse, model_id);
    if (a.model && a.model->ase) return impl_->client->publish_model(*a.model->ase, model_id);
    if (a.model) return impl_->client->publish_model(a.model->sys, model_id);
    throw Error("publish: model '" + a.model_id + "' is a published one already");
  });
}

std::string Client::submit(const std::string& command, const Model& model, const std::vector<std::string>& options) {
  return translated([&] {
    ase::JobSpec spec = ase::cli::job_spec_from_options(command, options);
    const ase::cli::ModelArgument& a = model.impl().argument;
    // The command's own checks of the model's kind (analyze, synthesize and
    // study need an ASE model), as ase-client makes them.
    const bool needs_ase = command == "analyze" || command == "synthesize" || command == "study";
    if (needs_ase && (a.sparse || (a.model && !a.model->ase))) {
      throw Error(command + ": " + (a.model ? a.model->source : std::string("the model")) +
                  " is not an ASE model (ase-aeroelastic/1); " + command + " needs one");
    }
    ase::cli::attach_model(spec, command, ase::cli::ModelArgument(a));
    return impl_->client->submit(spec, impl_->server_timeout);
  });
}

std::optional<Result> Client::wait(const std::string& job_id, std::chrono::milliseconds timeout,
                                   const std::function<void(double, const std::string&)>& progress) {
  return translated([&]() -> std::optional<Result> {
    const auto o = impl_->client->wait(job_id, timeout, progress);
    if (!o) return std::nullopt;
    return result_of(*o);
  });
}

Result Client::run(const std::string& command, const Model& model, const std::vector<std::string>& options,
                   const std::function<void(double, const std::string&)>& progress) {
  const std::string job = submit(command, model, options);
  for (;;) {
    if (auto r = wait(job, std::chrono::hours(24), progress)) return *r;
  }
}

std::optional<JobStatus> Client::status(const std::string& job_id, std::chrono::milliseconds wait) {
  return translated([&]() -> std::optional<JobStatus> {
    const auto s = impl_->client->status(job_id, wait);
    if (!s) return std::nullopt;
    return status_of(*s);
  });
}

std::vector<JobStatus> Client::jobs(std::chrono::milliseconds wait) {
  return translated([&] {
    std::vector<JobStatus> out;
    for (const auto& s : impl_->client->jobs(false, wait)) out.push_back(status_of(s));
    return out;
  });
}

std::optional<JobStatus> Client::cancel(const std::string& job_id, std::chrono::milliseconds wait) {
  return translated([&]() -> std::optional<JobStatus> {
    const ase::Client::CancelOutcome c = impl_->client->cancel_and_wait(job_id, wait);
    if (!c.status) return std::nullopt;
    return status_of(*c.status);
  });
}

}  // namespace asered
