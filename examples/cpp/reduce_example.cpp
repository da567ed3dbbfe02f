// reduce_example DOMAIN MODEL: the client library end to end against a
// running asered on DOMAIN (examples/cpp/CMakeLists.txt builds it):
//  1. publishes MODEL (a .json or .mat file) and reduces it to 2 states by
//     its id, with a progress callback, and prints the HSVs and the reduced A;
//  2. submits a long alpha sweep of a 400-state model built from matrices
//     and cancels it;
//  3. shows the error a bad option gives.
// Exit status 0 when each step did what it says.
#include <asered/client.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: reduce_example DOMAIN MODEL.json|MODEL.mat\n";
    return 2;
  }
  try {
    asered::ClientOptions options;
    options.domain = std::atoi(argv[1]);
    asered::Client client(options);
    std::cout << "servers:";
    for (const asered::ServerInfo& s : client.servers(std::chrono::seconds(20))) std::cout << " " << s.id;
    std::cout << "\n";

    // 1. Publish, reduce by id, read the reduced model.
    const asered::Model model = asered::Model::file(argv[2]);
    const std::string id = client.publish(model);
    const std::string job = client.submit("reduce", asered::Model::published(id), {"--order", "2"});
    const auto reduced = client.wait(job, std::chrono::minutes(5), [](double fraction, const std::string& stage) {
      std::printf("  %3.0f%% %s\n", 100 * fraction, stage.c_str());
    });
    if (!reduced || !reduced->succeeded()) {
      std::cerr << "reduce: " << (reduced ? asered::to_string(reduced->state) + ": " + reduced->message : "no end")
                << "\n";
      return 1;
    }
    std::cout << "reduce " << job << " on " << reduced->server_id << ": " << model.states() << " -> ";
    const auto r = reduced->reduced();
    std::cout << r->A.rows() << " states; hsv";
    for (double h : reduced->hsv()) std::cout << " " << h;
    std::cout << "\nA_r =\n" << r->A << "\n";

    // 2. A long job, cancelled: an alpha sweep of 400 states over 60 alphas.
    const int n = 400;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n), B = Eigen::MatrixXd::Ones(n, 1), C = Eigen::MatrixXd::Ones(1, n);
    for (int i = 0; i < n; ++i) A(i, i) = -1.0 - i;
    for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 0.5;
    const std::string sweep =
        client.submit("sweep", asered::Model::state_space(A, B, C, Eigen::MatrixXd(), "chain400"), {"--points", "60"});
    const auto ended = client.cancel(sweep, std::chrono::seconds(30));
    std::cout << "sweep " << sweep << ": " << (ended ? asered::to_string(ended->state) + " " + ended->message : "unknown")
              << "\n";
    if (!ended || ended->state != asered::JobState::kCancelled) return 1;

    // 3. A bad option: the command line's check, as an exception.
    try {
      client.submit("reduce", model, {"--order", "2", "--method", "fastest"});
      std::cerr << "a bad --method was accepted\n";
      return 1;
    } catch (const asered::Error& e) {
      std::cout << "bad option: " << e.what() << "\n";
    }
  } catch (const asered::Error& e) {
    std::cerr << "reduce_example: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
