// _asered: the Python binding of the client library (asered/client.h) with
// pybind11; the package python/asered/__init__.py builds the Pythonic API
// (keyword options, NumPy models, job handles, exceptions) on it.
#include <pybind11/chrono.h>
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <asered/client.h>

namespace py = pybind11;

PYBIND11_MODULE(_asered, m) {
  m.doc() = "asered client library (asered/client.h); use the asered package";
  py::register_exception<asered::Error>(m, "Error", PyExc_RuntimeError);

  py::enum_<asered::JobState>(m, "JobState")
      .value("QUEUED", asered::JobState::kQueued)
      .value("RUNNING", asered::JobState::kRunning)
      .value("SUCCEEDED", asered::JobState::kSucceeded)
      .value("FAILED", asered::JobState::kFailed)
      .value("CANCELLED", asered::JobState::kCancelled)
      .value("REJECTED", asered::JobState::kRejected);
  m.def("state_name", &asered::to_string);

  py::class_<asered::StateSpaceModel>(m, "StateSpaceModel")
      .def_readonly("A", &asered::StateSpaceModel::A)
      .def_readonly("B", &asered::StateSpaceModel::B)
      .def_readonly("C", &asered::StateSpaceModel::C)
      .def_readonly("D", &asered::StateSpaceModel::D);

  // Triplets from NumPy arrays (the package converts scipy.sparse to COO).
  using Indices = Eigen::Matrix<long long, Eigen::Dynamic, 1>;
  py::class_<asered::SparseMatrix>(m, "SparseMatrix")
      .def(py::init([](long long rows, long long cols, const Indices& row, const Indices& col,
                       const Eigen::VectorXd& value) {
             asered::SparseMatrix t;
             t.rows = rows;
             t.cols = cols;
             t.row.assign(row.data(), row.data() + row.size());
             t.col.assign(col.data(), col.data() + col.size());
             t.value.assign(value.data(), value.data() + value.size());
             return t;
           }),
           py::arg("rows"), py::arg("cols"), py::arg("row"), py::arg("col"), py::arg("value"))
      .def(py::init<>())
      .def_readonly("rows", &asered::SparseMatrix::rows)
      .def_readonly("cols", &asered::SparseMatrix::cols);

  py::class_<asered::Model>(m, "Model")
      .def_static("file", &asered::Model::file, py::arg("path"))
      .def_static("state_space", &asered::Model::state_space, py::arg("A"), py::arg("B"), py::arg("C"),
                  py::arg("D") = Eigen::MatrixXd(), py::arg("name") = "")
      .def_static("sparse", &asered::Model::sparse, py::arg("A"), py::arg("B"), py::arg("C"),
                  py::arg("D") = Eigen::MatrixXd(), py::arg("E") = asered::SparseMatrix(), py::arg("name") = "")
      .def_static("published", &asered::Model::published, py::arg("model_id"))
      .def_property_readonly("states", &asered::Model::states);

  py::class_<asered::ServerInfo>(m, "ServerInfo")
      .def_readonly("id", &asered::ServerInfo::id)
      .def_readonly("version", &asered::ServerInfo::version)
      .def_readonly("workers", &asered::ServerInfo::workers)
      .def_readonly("queue_depth", &asered::ServerInfo::queue_depth)
      .def_readonly("running", &asered::ServerInfo::running)
      .def_readonly("accepting", &asered::ServerInfo::accepting)
      .def_readonly("capabilities", &asered::ServerInfo::capabilities);

  py::class_<asered::JobStatus>(m, "JobStatus")
      .def_readonly("job_id", &asered::JobStatus::job_id)
      .def_readonly("server_id", &asered::JobStatus::server_id)
      .def_readonly("state", &asered::JobStatus::state)
      .def_readonly("progress", &asered::JobStatus::progress)
      .def_readonly("stage", &asered::JobStatus::stage)
      .def_readonly("message", &asered::JobStatus::message);

  py::class_<asered::Result>(m, "Result")
      .def_readonly("job_id", &asered::Result::job_id)
      .def_readonly("server_id", &asered::Result::server_id)
      .def_readonly("state", &asered::Result::state)
      .def_readonly("message", &asered::Result::message)
      .def_readonly("document", &asered::Result::document)
      .def_readonly("server_lost", &asered::Result::server_lost)
      .def("succeeded", &asered::Result::succeeded)
      .def("reduced", &asered::Result::reduced)
      .def("hsv", &asered::Result::hsv);

  py::class_<asered::ClientOptions>(m, "ClientOptions")
      .def(py::init<>())
      .def_readwrite("domain", &asered::ClientOptions::domain)
      .def_readwrite("profile", &asered::ClientOptions::profile)
      .def_readwrite("client_id", &asered::ClientOptions::client_id)
      .def_readwrite("security", &asered::ClientOptions::security)
      .def_readwrite("server", &asered::ClientOptions::server)
      .def_readwrite("embedded", &asered::ClientOptions::embedded)
      .def_readwrite("server_timeout", &asered::ClientOptions::server_timeout);

  // Every call that waits on DDS releases the GIL; a progress callback
  // takes it back (pybind11's std::function wrapper acquires it).
  using release = py::call_guard<py::gil_scoped_release>;
  py::class_<asered::Client>(m, "Client")
      .def(py::init<asered::ClientOptions>(), release())
      .def_property_readonly("client_id", &asered::Client::client_id)
      .def("servers", &asered::Client::servers, py::arg("wait"), release())
      .def("publish", &asered::Client::publish, py::arg("model"), py::arg("model_id") = "", release())
      .def("submit", &asered::Client::submit, py::arg("command"), py::arg("model"), py::arg("options"), release())
      .def("wait", &asered::Client::wait, py::arg("job_id"), py::arg("timeout"), py::arg("progress") = nullptr,
           release())
      .def("status", &asered::Client::status, py::arg("job_id"), py::arg("wait"), release())
      .def("jobs", &asered::Client::jobs, py::arg("wait"), release())
      .def("cancel", &asered::Client::cancel, py::arg("job_id"), py::arg("wait"), release());
}
