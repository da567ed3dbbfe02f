// The readers the kinds' figures share (figure.h: numbers of a document,
// required fields, titles, marker curves) and reading a result document from
// a file (read_result_document). Calls core/errors.h and nlohmann::json.
#include "plot/figure.h"
#include "plot/plot.h"

#include <algorithm>
#include <fstream>

#include "core/errors.h"

namespace ase::plot {
namespace detail {

double num(const nlohmann::json& j) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
  }
  return kNaN;
}

std::vector<double> nums(const nlohmann::json& j) {
  std::vector<double> v;
  if (j.is_array()) {
    for (const auto& x : j) v.push_back(num(x));
  }
  return v;
}

std::vector<double> positive(std::vector<double> v) {
  for (double& x : v) {
    if (!(x > 0) || !std::isfinite(x)) x = kNaN;
  }
  return v;
}

bool any_finite(const std::vector<double>& v) {
  return std::any_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

std::string g4(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", x);
  return b;
}

const nlohmann::json& field(const nlohmann::json& doc, const std::string& key, const std::string& kind) {
  if (!doc.is_object() || !doc.contains(key)) {
    throw InvalidInput("plot: the " + kind + " document lacks '" + key + "'");
  }
  return doc.at(key);
}

Curve vertical(Figure& f, double x, double y0, double y1, const std::string& title, const std::string& color) {
  return {f.data({{x, x}, {y0, y1}}), "1:2", "lines dt 2 lw 1.5 lc rgb \"" + color + "\"", title};
}

Curve horizontal(Figure& f, double x0, double x1, double y, const std::string& title, const std::string& color) {
  return {f.data({{x0, x1}, {y, y}}), "1:2", "lines dt 3 lw 2 lc rgb \"" + color + "\"", title};
}

std::pair<double, double> finite_range(const std::vector<double>& v) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double x : v) {
    if (std::isfinite(x)) {
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
  }
  return {lo, hi};
}

std::string header_title(const nlohmann::json& r, const std::string& what) {
  std::string t;
  if (r.contains("model") && r["model"].is_object() && r["model"].contains("name") &&
      r["model"]["name"].is_string() && !r["model"]["name"].get<std::string>().empty()) {
    t = r["model"]["name"].get<std::string>() + ": ";
  }
  t += what;
  if (r.contains("job_id") && r["job_id"].is_string()) t += "  (job " + r["job_id"].get<std::string>().substr(0, 8);
  if (r.contains("server") && r["server"].is_string()) {
    t += std::string(r.contains("job_id") ? ", " : "  (") + "server " + r["server"].get<std::string>();
  }
  if (r.contains("job_id") || r.contains("server")) t += ")";
  return t;
}

}  // namespace detail

nlohmann::json read_result_document(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InvalidInput("plot: cannot read '" + path + "'");
  nlohmann::json doc;
  try {
    in >> doc;
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput("plot: '" + path + "' is not JSON (" + e.what() + ")");
  }
  if (doc.is_object() && doc.contains("job")) return doc;
  if (doc.is_object() && doc.contains("metadata") && doc["metadata"].is_object() &&
      doc["metadata"].contains("reduction") && doc["metadata"]["reduction"].is_object()) {
    nlohmann::json r = doc["metadata"]["reduction"];
    r["job"] = "reduce";
    return r;
  }
  throw InvalidInput("plot: '" + path + "' is neither a result document (the --json output of a job) nor a "
                     "reduced model with metadata.reduction (reduce -o FILE.json)");
}

}  // namespace ase::plot
