#include "io/ase_json.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "core/errors.h"
#include "io/json.h"
#include "io/mat.h"
#include "io/model_file.h"

namespace ase {
namespace {

using json = nlohmann::json;

void check_keys(const json& obj, const std::set<std::string>& allowed, const std::string& ctx) {
  if (!obj.is_object()) throw InvalidInput(ctx + ": expected an object");
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    if (allowed.count(it.key()) == 0) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw InvalidInput(ctx + ": unknown key \"" + it.key() + "\" (expected " + list + ")");
    }
  }
}

const json& need(const json& obj, const std::string& key, const std::string& ctx) {
  if (!obj.contains(key)) throw InvalidInput(ctx + ": \"" + key + "\" is missing");
  return obj.at(key);
}

double number(const json& j, const std::string& ctx) {
  if (!j.is_number()) throw InvalidInput(ctx + ": expected a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw InvalidInput(ctx + ": not finite");
  return v;
}

int integer(const json& j, const std::string& ctx) {
  if (!j.is_number_integer()) throw InvalidInput(ctx + ": expected an integer");
  return j.get<int>();
}

std::string text(const json& j, const std::string& ctx) {
  if (!j.is_string()) throw InvalidInput(ctx + ": expected a string");
  return j.get<std::string>();
}

std::vector<double> numbers(const json& j, const std::string& ctx) {
  if (!j.is_array()) throw InvalidInput(ctx + ": expected an array of numbers");
  std::vector<double> v;
  for (size_t i = 0; i < j.size(); ++i) v.push_back(number(j[i], ctx + "[" + std::to_string(i) + "]"));
  return v;
}

std::vector<std::string> strings(const json& j, const std::string& ctx) {
  if (!j.is_array()) throw InvalidInput(ctx + ": expected an array of strings");
  std::vector<std::string> v;
  for (size_t i = 0; i < j.size(); ++i) v.push_back(text(j[i], ctx + "[" + std::to_string(i) + "]"));
  return v;
}

Eigen::MatrixXd matrix(const json& j, const std::string& ctx) { return matrix_from_json(j, ctx); }

}  // namespace

json ase_model_to_json(const AseModel& m) {
  m.validate("ase_model_to_json");
  const std::string ctx = "ase_model_to_json";
  json structure = {{"mass", matrix_to_json(m.mass, ctx)},
                    {"damping", matrix_to_json(m.damping, ctx)},
                    {"stiffness", matrix_to_json(m.stiffness, ctx)}};
  if (!m.mode_names.empty()) structure["mode_names"] = m.mode_names;
  json sensors = {{"phi", matrix_to_json(m.sensors, ctx)}, {"output_kind", to_string(m.output_kind)}};
  if (!m.sensor_names.empty()) sensors["names"] = m.sensor_names;
  json B = json::array();
  for (const auto& b : m.aero.B) B.push_back(matrix_to_json(b, ctx));
  json aero = {{"reference_chord", m.reference_chord},
               {"lags", m.aero.lags},
               {"n_controls", m.aero.n_controls},
               {"n_gusts", m.aero.n_gusts},
               {"A0", matrix_to_json(m.aero.A0, ctx)},
               {"A1", matrix_to_json(m.aero.A1, ctx)},
               {"A2", matrix_to_json(m.aero.A2, ctx)},
               {"B", B}};
  json controls = json::array();
  for (const auto& c : m.controls) {
    json cj = {{"name", c.name}};
    if (m.form == AseForm::kHammerand) {
      cj["r"] = matrix_to_json(c.r, ctx);
      cj["stiffness"] = c.stiffness;
      cj["rate_feedback"] = c.rate_feedback;
    } else {
      cj["actuator"] = {{"num", c.actuator.num}, {"den", c.actuator.den}};
    }
    controls.push_back(cj);
  }
  return json{{"format", kAseModelFormatTag},
              {"name", m.name},
              {"form", to_string(m.form)},
              {"metadata", m.metadata},
              {"structure", structure},
              {"sensors", sensors},
              {"aerodynamics", aero},
              {"controls", controls},
              {"gust", {{"enabled", m.gust.enabled}, {"sigma", m.gust.sigma},
                        {"scale_length", m.gust.scale_length}}},
              {"flight", {{"velocity", m.flight.velocity},
                          {"dynamic_pressure", m.flight.dynamic_pressure}}},
              {"density", m.density}};
}

AseModel ase_model_from_json(const json& doc, const std::string& ctx) {
  check_keys(doc, {"format", "name", "form", "metadata", "structure", "sensors", "aerodynamics",
                   "controls", "gust", "flight", "density"},
             ctx);
  const std::string format = text(need(doc, "format", ctx), ctx + ": format");
  if (format != kAseModelFormatTag) {
    throw InvalidInput(ctx + ": format is \"" + format + "\", expected \"" + kAseModelFormatTag + "\"");
  }
  AseModel m;
  if (doc.contains("name")) m.name = text(doc["name"], ctx + ": name");
  m.form = parse_ase_form(text(need(doc, "form", ctx), ctx + ": form"));
  if (doc.contains("metadata")) m.metadata = doc["metadata"];

  const json& s = need(doc, "structure", ctx);
  const std::string sc = ctx + ": structure";
  check_keys(s, {"mass", "damping", "stiffness", "mode_names", "fe"}, sc);
  // Finite-element form ([H] eqs 2-7): M, C_d, K over the FE DOFs and either
  // the mode shapes Phi or the number of modes to compute by eq 5. Sensor
  // rows and control rows r may then be given over the FE DOFs; they are
  // projected on the modes (y = Phi_s Phi xi; delta = r Phi xi, eq 18).
  Eigen::MatrixXd fe_phi;
  if (s.contains("fe")) {
    if (s.contains("mass") || s.contains("stiffness") || s.contains("damping")) {
      throw InvalidInput(sc + ": give either modal mass/damping/stiffness or \"fe\", not both");
    }
    const json& fe = s["fe"];
    const std::string fc = sc + ".fe";
    check_keys(fe, {"M", "C", "K", "Phi", "modes"}, fc);
    const Eigen::MatrixXd M = matrix(need(fe, "M", fc), fc + ".M");
    const Eigen::MatrixXd K = matrix(need(fe, "K", fc), fc + ".K");
    const Eigen::MatrixXd C = fe.contains("C") ? matrix(fe["C"], fc + ".C") : Eigen::MatrixXd::Zero(M.rows(), M.cols());
    if (M.rows() != M.cols() || K.rows() != M.rows() || K.cols() != M.cols() || C.rows() != M.rows() ||
        C.cols() != M.cols()) {
      throw InvalidInput(fc + ": M, C and K must be square and of one size");
    }
    if (fe.contains("Phi")) {
      fe_phi = matrix(fe["Phi"], fc + ".Phi");
      if (fe_phi.rows() != M.rows() || fe_phi.cols() < 1) {
        throw InvalidInput(fc + ".Phi has " + std::to_string(fe_phi.rows()) + " rows; the FE model has " +
                           std::to_string(M.rows()) + " DOFs");
      }
      m.mass = fe_phi.transpose() * M * fe_phi;       // eq 2
      m.damping = fe_phi.transpose() * C * fe_phi;    // eq 3
      m.stiffness = fe_phi.transpose() * K * fe_phi;  // eq 4
    } else {
      const ModalReduction r = modal_reduction(M, C, K, integer(need(fe, "modes", fc), fc + ".modes"));
      fe_phi = r.Phi;
      m.mass = r.mass;
      m.damping = r.damping;
      m.stiffness = r.stiffness;
    }
  } else {
    m.mass = matrix(need(s, "mass", sc), sc + ".mass");
    m.damping = s.contains("damping") ? matrix(s["damping"], sc + ".damping")
                                      : Eigen::MatrixXd::Zero(m.mass.rows(), m.mass.cols());
    m.stiffness = matrix(need(s, "stiffness", sc), sc + ".stiffness");
  }
  if (s.contains("mode_names")) m.mode_names = strings(s["mode_names"], sc + ".mode_names");
  auto project = [&](const Eigen::MatrixXd& rows) -> Eigen::MatrixXd {
    if (fe_phi.size() > 0 && rows.cols() == fe_phi.rows() && rows.cols() != fe_phi.cols()) return rows * fe_phi;
    return rows;
  };

  const json& se = need(doc, "sensors", ctx);
  const std::string sec = ctx + ": sensors";
  check_keys(se, {"phi", "names", "output_kind"}, sec);
  m.sensors = project(matrix(need(se, "phi", sec), sec + ".phi"));
  if (se.contains("names")) m.sensor_names = strings(se["names"], sec + ".names");
  if (se.contains("output_kind")) {
    m.output_kind = parse_output_kind(text(se["output_kind"], sec + ".output_kind"));
  }

  const json& a = need(doc, "aerodynamics", ctx);
  const std::string ac = ctx + ": aerodynamics";
  check_keys(a, {"reference_chord", "lags", "n_controls", "n_gusts", "A0", "A1", "A2", "B"}, ac);
  m.reference_chord = number(need(a, "reference_chord", ac), ac + ".reference_chord");
  m.aero.lags = numbers(need(a, "lags", ac), ac + ".lags");
  m.aero.n_controls = a.contains("n_controls") ? integer(a["n_controls"], ac + ".n_controls") : 0;
  m.aero.n_gusts = a.contains("n_gusts") ? integer(a["n_gusts"], ac + ".n_gusts") : 0;
  m.aero.A0 = matrix(need(a, "A0", ac), ac + ".A0");
  m.aero.n_modes = static_cast<int>(m.aero.A0.rows());
  m.aero.A1 = a.contains("A1") ? matrix(a["A1"], ac + ".A1") : Eigen::MatrixXd::Zero(m.aero.A0.rows(), m.aero.A0.cols());
  m.aero.A2 = a.contains("A2") ? matrix(a["A2"], ac + ".A2") : Eigen::MatrixXd::Zero(m.aero.A0.rows(), m.aero.A0.cols());
  const json& B = need(a, "B", ac);
  if (!B.is_array()) throw InvalidInput(ac + ".B: expected an array of matrices, one per lag");
  for (size_t l = 0; l < B.size(); ++l) {
    m.aero.B.push_back(matrix(B[l], ac + ".B[" + std::to_string(l) + "]"));
  }

  if (doc.contains("controls")) {
    const json& cs = doc["controls"];
    if (!cs.is_array()) throw InvalidInput(ctx + ": controls: expected an array");
    for (size_t i = 0; i < cs.size(); ++i) {
      const std::string cc = ctx + ": controls[" + std::to_string(i) + "]";
      check_keys(cs[i], {"name", "r", "stiffness", "rate_feedback", "actuator"}, cc);
      ControlSurface c;
      if (cs[i].contains("name")) c.name = text(cs[i]["name"], cc + ".name");
      if (m.form == AseForm::kHammerand) {
        const Eigen::MatrixXd r = matrix(need(cs[i], "r", cc), cc + ".r");
        if (r.rows() != 1) throw InvalidInput(cc + ".r: expected one row, got " + std::to_string(r.rows()));
        c.r = project(r).row(0);
        c.stiffness = number(need(cs[i], "stiffness", cc), cc + ".stiffness");
        c.rate_feedback =
            cs[i].contains("rate_feedback") ? number(cs[i]["rate_feedback"], cc + ".rate_feedback") : 0.0;
        if (cs[i].contains("actuator")) {
          throw InvalidInput(cc + ": \"actuator\" belongs to the nasa form; the hammerand form uses r, stiffness, rate_feedback");
        }
      } else {
        const json& act = need(cs[i], "actuator", cc);
        check_keys(act, {"num", "den"}, cc + ".actuator");
        c.actuator.num = numbers(need(act, "num", cc + ".actuator"), cc + ".actuator.num");
        c.actuator.den = numbers(need(act, "den", cc + ".actuator"), cc + ".actuator.den");
        if (cs[i].contains("r")) throw InvalidInput(cc + ": \"r\" belongs to the hammerand form");
      }
      m.controls.push_back(c);
    }
  }
  if (doc.contains("gust")) {
    const json& g = doc["gust"];
    const std::string gc = ctx + ": gust";
    check_keys(g, {"enabled", "sigma", "scale_length"}, gc);
    if (g.contains("enabled")) {
      if (!g["enabled"].is_boolean()) throw InvalidInput(gc + ".enabled: expected true or false");
      m.gust.enabled = g["enabled"].get<bool>();
    }
    if (g.contains("sigma")) m.gust.sigma = number(g["sigma"], gc + ".sigma");
    if (g.contains("scale_length")) m.gust.scale_length = number(g["scale_length"], gc + ".scale_length");
  }
  if (doc.contains("density")) m.density = number(doc["density"], ctx + ": density");
  const json& f = need(doc, "flight", ctx);
  const std::string fc = ctx + ": flight";
  check_keys(f, {"velocity", "dynamic_pressure", "density"}, fc);
  m.flight.velocity = number(need(f, "velocity", fc), fc + ".velocity");
  if (f.contains("dynamic_pressure")) {
    m.flight.dynamic_pressure = number(f["dynamic_pressure"], fc + ".dynamic_pressure");
  } else if (f.contains("density")) {
    m.flight = FlightCondition::from_density(m.flight.velocity, number(f["density"], fc + ".density"));
  } else {
    m.flight = FlightCondition::from_density(m.flight.velocity, m.density);
  }
  m.validate(ctx);
  return m;
}

json gaf_table_to_json(const GafTable& t) {
  t.validate("gaf_table_to_json");
  json re = json::array(), im = json::array();
  for (int r = 0; r < t.n_modes; ++r) {
    json rr = json::array(), ri = json::array();
    for (int c = 0; c < t.Q[0].cols(); ++c) {
      json cr = json::array(), ci = json::array();
      for (size_t j = 0; j < t.k.size(); ++j) {
        cr.push_back(t.Q[j](r, c).real());
        ci.push_back(t.Q[j](r, c).imag());
      }
      rr.push_back(cr);
      ri.push_back(ci);
    }
    re.push_back(rr);
    im.push_back(ri);
  }
  return json{{"format", kGafFormatTag}, {"k", t.k},         {"n_controls", t.n_controls},
              {"n_gusts", t.n_gusts},    {"real", re},       {"imag", im}};
}

GafTable gaf_table_from_json(const json& doc, const std::string& ctx) {
  check_keys(doc, {"format", "k", "n_controls", "n_gusts", "real", "imag", "metadata"}, ctx);
  const std::string format = text(need(doc, "format", ctx), ctx + ": format");
  if (format != kGafFormatTag) {
    throw InvalidInput(ctx + ": format is \"" + format + "\", expected \"" + kGafFormatTag + "\"");
  }
  GafTable t;
  t.k = numbers(need(doc, "k", ctx), ctx + ": k");
  t.n_controls = doc.contains("n_controls") ? integer(doc["n_controls"], ctx + ": n_controls") : 0;
  t.n_gusts = doc.contains("n_gusts") ? integer(doc["n_gusts"], ctx + ": n_gusts") : 0;
  const json& re = need(doc, "real", ctx);
  const json& im = need(doc, "imag", ctx);
  if (!re.is_array() || re.empty()) throw InvalidInput(ctx + ": real: expected modes x columns x frequencies");
  const size_t rows = re.size();
  t.n_modes = static_cast<int>(rows);
  const int cols = t.n_modes + t.n_controls + t.n_gusts;
  t.Q.assign(t.k.size(), Eigen::MatrixXcd::Zero(t.n_modes, cols));
  auto read = [&](const json& a, bool imag_part) {
    const std::string name = imag_part ? "imag" : "real";
    if (!a.is_array() || a.size() != rows) {
      throw InvalidInput(ctx + ": " + name + " has " + std::to_string(a.is_array() ? a.size() : 0) +
                         " rows, expected " + std::to_string(rows));
    }
    for (size_t r = 0; r < rows; ++r) {
      if (!a[r].is_array() || static_cast<int>(a[r].size()) != cols) {
        throw InvalidInput(ctx + ": " + name + "[" + std::to_string(r) + "] must hold " +
                           std::to_string(cols) + " columns (modes + controls + gusts)");
      }
      for (int c = 0; c < cols; ++c) {
        const std::vector<double> v =
            numbers(a[r][c], ctx + ": " + name + "[" + std::to_string(r) + "][" + std::to_string(c) + "]");
        if (v.size() != t.k.size()) {
          throw InvalidInput(ctx + ": " + name + "[" + std::to_string(r) + "][" + std::to_string(c) +
                             "] has " + std::to_string(v.size()) + " frequencies, k has " +
                             std::to_string(t.k.size()));
        }
        for (size_t j = 0; j < v.size(); ++j) {
          auto& q = t.Q[j](static_cast<int>(r), c);
          q = imag_part ? std::complex<double>(q.real(), v[j]) : std::complex<double>(v[j], q.imag());
        }
      }
    }
  };
  read(re, false);
  read(im, true);
  t.validate(ctx);
  return t;
}

AseModel read_ase_model_file(const std::string& path) {
  const std::string ctx = "read_ase_model_file: " + path;
  const json doc = read_json_document(path, ctx);
  return ase_model_from_json(doc, ctx);
}

void write_ase_model_file(const std::string& path, const AseModel& model) {
  // An extension names the format: the ingredients have a JSON form only.
  if (std::filesystem::path(path).extension().string() != ".json") {
    throw InvalidInput("write_ase_model_file: " + path + ": an ASE model (its ingredients) is written as .json; "
                       "a .mat file holds a state space (write_model_file)");
  }
  write_text_file(path, pretty_json(ase_model_to_json(model)) + "\n", "write_ase_model_file");
}

GafTable read_gaf_file(const std::string& path) {
  const std::string ctx = "read_gaf_file: " + path;
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".json") return gaf_table_from_json(read_json_document(path, ctx), ctx);
  if (ext != ".mat") throw InvalidInput(ctx + ": unknown extension (expected .json or .mat)");
  GafTable t;
  try {
    const MatArray k = read_mat_array(path, "k");
    const MatArray Q = read_mat_array(path, "Q");
    t.k = k.re;
    auto scalar = [&](const char* name) {
      const auto vars = read_mat_variables(path, {name});
      if (vars.count(name) == 0) return 0;
      const Eigen::MatrixXd& v = vars.at(name);
      if (v.size() != 1) throw InvalidInput(ctx + ": variable '" + name + "' must be a scalar");
      return static_cast<int>(v(0, 0));
    };
    t.n_controls = scalar("n_controls");
    t.n_gusts = scalar("n_gusts");
    const size_t nk = t.k.size();
    const size_t d0 = Q.dims.size() > 0 ? Q.dims[0] : 0, d1 = Q.dims.size() > 1 ? Q.dims[1] : 0;
    const size_t d2 = Q.dims.size() > 2 ? Q.dims[2] : 1;
    if (Q.dims.size() > 3 || d2 != nk) {
      throw InvalidInput(ctx + ": Q must be modes x columns x frequencies with " + std::to_string(nk) +
                         " frequencies (the length of k)");
    }
    t.n_modes = static_cast<int>(d0);
    if (static_cast<int>(d1) != t.n_modes + t.n_controls + t.n_gusts) {
      throw InvalidInput(ctx + ": Q has " + std::to_string(d1) + " columns; modes + n_controls + n_gusts = " +
                         std::to_string(t.n_modes + t.n_controls + t.n_gusts));
    }
    for (size_t j = 0; j < nk; ++j) {
      Eigen::MatrixXcd M(static_cast<int>(d0), static_cast<int>(d1));
      for (size_t c = 0; c < d1; ++c) {
        for (size_t r = 0; r < d0; ++r) {
          const size_t idx = r + d0 * (c + d1 * j);
          M(static_cast<int>(r), static_cast<int>(c)) = {Q.re[idx], Q.im.empty() ? 0.0 : Q.im[idx]};
        }
      }
      t.Q.push_back(M);
    }
  } catch (const InvalidInput& e) {
    const std::string msg = e.what();
    if (msg.rfind(ctx, 0) == 0) throw;
    throw InvalidInput(ctx + ": " + msg);
  }
  t.validate(ctx);
  return t;
}

void write_gaf_file(const std::string& path, const GafTable& t) {
  t.validate("write_gaf_file");
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".json") {
    write_text_file(path, gaf_table_to_json(t).dump() + "\n", "write_gaf_file");
    return;
  }
  if (ext != ".mat") throw InvalidInput("write_gaf_file: " + path + ": unknown extension (expected .json or .mat)");
  MatArray k{{1, t.k.size()}, t.k, {}};
  MatArray Q;
  const size_t d0 = t.n_modes, d1 = t.Q[0].cols(), nk = t.k.size();
  Q.dims = {d0, d1, nk};
  Q.re.resize(d0 * d1 * nk);
  Q.im.resize(d0 * d1 * nk);
  for (size_t j = 0; j < nk; ++j) {
    for (size_t c = 0; c < d1; ++c) {
      for (size_t r = 0; r < d0; ++r) {
        const size_t idx = r + d0 * (c + d1 * j);
        Q.re[idx] = t.Q[j](static_cast<int>(r), static_cast<int>(c)).real();
        Q.im[idx] = t.Q[j](static_cast<int>(r), static_cast<int>(c)).imag();
      }
    }
  }
  MatArray nc{{1, 1}, {static_cast<double>(t.n_controls)}, {}};
  MatArray ng{{1, 1}, {static_cast<double>(t.n_gusts)}, {}};
  write_mat_arrays(path, {{"k", k}, {"Q", Q}, {"n_controls", nc}, {"n_gusts", ng}});
}

}  // namespace ase
