#include "budgets.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace ase::server {

namespace {

// One entry of the file over `b`, key by key; an unknown key or a bad value
// is an error naming both.
void apply(const nlohmann::json& j, Budget& b, const std::string& where) {
  if (!j.is_object()) throw std::runtime_error(where + " is not an object");
  for (const auto& [key, v] : j.items()) {
    if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0) {
      throw std::runtime_error(where + "." + key + " must be a number >= 0");
    }
    const double x = v.get<double>();
    const auto count = [&] { return static_cast<size_t>(x); };
    const auto mib = [&] { return static_cast<uint64_t>(x * (1 << 20)); };
    if (key == "queued") b.queued = count();
    else if (key == "running") b.running = count();
    else if (key == "model_mib") b.model_bytes = mib();
    else if (key == "models") b.models = count();
    else if (key == "results") b.results = count();
    else if (key == "result_mib") b.result_bytes = mib();
    else if (key == "rejections") b.rejections = count();
    else if (key == "rejection_retention_s") b.rejection_retention_s = x;
    else if (key == "requests_per_s") b.requests_per_s = x;
    else if (key == "request_burst") b.request_burst = x;
    else if (key == "intake_backlog") b.intake_backlog = count();
    else throw std::runtime_error(where + ": unknown key '" + key + "'");
  }
}

}  // namespace

Budgets Budgets::load(const std::string& path, Budget defaults) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("budgets file " + path + " cannot be read");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw std::runtime_error("budgets file " + path + ": " + e.what());
  }
  Budgets out(defaults);
  if (!j.is_object()) throw std::runtime_error("budgets file " + path + " is not a JSON object");
  for (const auto& [key, v] : j.items()) {
    if (key != "default" && key != "analysts") {
      throw std::runtime_error("budgets file " + path + ": unknown key '" + key + "' (default, analysts)");
    }
  }
  if (j.contains("default")) apply(j["default"], out.default_, "budgets file " + path + ": default");
  if (j.contains("analysts")) {
    if (!j["analysts"].is_object()) throw std::runtime_error("budgets file " + path + ": analysts is not an object");
    for (const auto& [name, entry] : j["analysts"].items()) {
      Budget b = out.default_;
      apply(entry, b, "budgets file " + path + ": analysts." + name);
      out.analysts_[name] = b;
    }
  }
  return out;
}

const Budget& Budgets::of(const std::string& client_id) const {
  const auto it = analysts_.find(client_id);
  return it == analysts_.end() ? default_ : it->second;
}

std::string format_bytes(uint64_t bytes) {
  char buf[32];
  if (bytes >= (uint64_t(1) << 30)) std::snprintf(buf, sizeof buf, "%.1f GiB", bytes / double(1 << 30));
  else if (bytes >= (uint64_t(10) << 20)) std::snprintf(buf, sizeof buf, "%.0f MiB", bytes / double(1 << 20));
  else std::snprintf(buf, sizeof buf, "%.1f MiB", bytes / double(1 << 20));
  return buf;
}

}  // namespace ase::server
