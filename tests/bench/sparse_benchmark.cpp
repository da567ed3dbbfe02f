// Low-rank balanced truncation of the NICONET rail models to order 20: one
// row per model with n, ADI iterations and factor ranks (controllability /
// observability), relative ADI residuals, wall time and peak resident memory
// (VmHWM of /proc/self/status, taken before the dense comparison), and for
// n <= 2000 the time of the dense path (balanced_truncation on E^{-1} A) to
// the same order. Each model runs in its own child process, so VmHWM is that
// model's peak. Usage: sparse_benchmark [--no-dense] [model ...], where a model is a
// NICONET file name (read from <shared data>/niconet/<model>.mat) or
// wing:<n>, the generated FE wing of sparse_wing.h with about n states
// (default: rail_1357 rail_5177 wing:100 wing:250 wing:1000 wing:2000 wing:10000
// wing:100000).

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "reduction/balanced_truncation.h"
#include "sparse/lowrank_balanced_truncation.h"
#include "io/sparse_file.h"
#include "sparse/sparse_model.h"
#include "aeroelastic/sparse_wing.h"
#include "support/test_data.h"

namespace {

long vm_hwm_kib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

bool g_dense = true;  // --no-dense: skip the dense comparison

int run(const std::string& name) {
  const std::string path = name.rfind("wing:", 0) == 0 ? std::string() : ase::test::data_path("niconet/" + name + ".mat");
  try {
    const auto t0 = std::chrono::steady_clock::now();
    ase::SparseDescriptorModel model;
    if (name.rfind("wing:", 0) == 0) {
      ase::SparseWingParameters p;
      p.wing.elements = ase::sparse_wing_elements_for(std::stol(name.substr(5)), p.wing.lags, p.gust);
      model = ase::generate_sparse_wing(p).model;
    } else {
      model = ase::read_sparse_mat(path);
    }
    const auto t1 = std::chrono::steady_clock::now();
    ase::LowRankBalancedTruncationOptions o;
    o.order = 20;
    const ase::LowRankBalancedTruncationResult r = ase::lowrank_balanced_truncation(model, o);
    const auto t2 = std::chrono::steady_clock::now();
    const double t_read = std::chrono::duration<double>(t1 - t0).count();
    const double t_red = std::chrono::duration<double>(t2 - t1).count();
    const double hwm_mib = vm_hwm_kib() / 1024.0;  // before the dense comparison below
    // The dense path (E^{-1} A, Hammarling, square root) for comparison, where feasible.
    double t_dense = -1;
    if (g_dense && model.n() <= 2000) {
      const auto t3 = std::chrono::steady_clock::now();
      ase::BalancedTruncationOptions bo;
      bo.order = 20;
      bo.marginal_tol = 1e-18;  // stiff FE wing: ||E^-1 A||_F ~ 1e10 would widen the marginal band
      ase::balanced_truncation(ase::to_dense_state_space(model), bo);
      t_dense = std::chrono::duration<double>(std::chrono::steady_clock::now() - t3).count();
    }
    std::printf("%-10s %6d %5d/%-5d %5d/%-5d %9.2e/%-9.2e %6d %8.3f %8.3f %9.1f %16.9e %10.3e %8s\n", name.c_str(),
                model.n(), r.adi_c.iterations, r.adi_o.iterations, static_cast<int>(r.adi_c.Z.cols()),
                static_cast<int>(r.adi_o.Z.cols()), r.adi_c.residual, r.adi_o.residual, r.factorizations,
                t_read, t_red, hwm_mib, r.hsv(0), r.error_bound,
                t_dense < 0 ? "-" : std::to_string(t_dense).substr(0, 6).c_str());
    std::fflush(stdout);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", name.c_str(), e.what());
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> models;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--no-dense") {
      g_dense = false;
    } else {
      models.emplace_back(argv[i]);
    }
  }
  if (models.empty()) models = {"rail_1357", "rail_5177", "wing:100",   "wing:250",    "wing:1000",
              "wing:2000", "wing:10000", "wing:100000"};
  std::printf("%-10s %6s %11s %11s %19s %6s %8s %8s %9s %16s %10s %8s\n", "model", "n", "ADI it c/o", "rank c/o",
              "residual c/o", "LUs", "load s", "reduce s", "VmHWM MiB", "sigma_1", "bound r=20", "dense s");
  std::fflush(stdout);
  int failures = 0;
  for (const std::string& name : models) {
    const pid_t pid = fork();
    if (pid == 0) _exit(run(name));
    int status = 0;
    if (pid < 0 || waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) ++failures;
  }
  return failures == 0 ? 0 : 1;
}
