#include "support/test_data.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/errors.h"

#ifndef ASE_SHARED_DATA_DIR
#error "ASE_SHARED_DATA_DIR must be defined (tests/CMakeLists.txt does it for ase_test_support)"
#endif

namespace ase::test {

namespace fs = std::filesystem;

std::string shared_data_dir() {
  const char* env = std::getenv("ASE_SHARED_DATA_DIR");
  const std::string dir = (env != nullptr && *env != '\0') ? std::string(env) : std::string(ASE_SHARED_DATA_DIR);
  return fs::path(dir).lexically_normal().string();
}

std::string data_path(const std::string& relpath) { return (fs::path(shared_data_dir()) / relpath).string(); }

bool shared_data_dir_present() {
  std::error_code ec;
  return fs::is_directory(shared_data_dir(), ec);
}

bool data_file_present(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

namespace {

std::vector<std::string> read_lines(const std::string& fn, const std::string& path) {
  if (!data_file_present(path)) throw InvalidInput(fn + ": " + path + ": file does not exist");
  std::ifstream in(path);
  if (!in) throw InvalidInput(fn + ": " + path + ": cannot be opened");
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

std::string first_word(const std::string& s) {
  std::istringstream is(s);
  std::string w;
  is >> w;
  return w;
}

/// Parses a Fortran real: optional sign, digits with optional '.', optional
/// exponent with E or D (-.6D0, 1.E-1, 12.500). Returns false for anything else.
bool parse_fortran_real(std::string tok, double* out) {
  if (tok.empty()) return false;
  for (char& c : tok) {
    if (c == 'D' || c == 'd') c = 'E';
  }
  // Reject what strtod accepts but Fortran does not (hex, inf, nan).
  for (char c : tok) {
    if (!(std::isdigit(static_cast<unsigned char>(c)) || c == '+' || c == '-' || c == '.' || c == 'E' || c == 'e')) {
      return false;
    }
  }
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(tok.c_str(), &end);
  if (end != tok.c_str() + tok.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

/// Fortran list-directed input over the lines of a file: every read() starts
/// at the line after the previous read's last line (a new record), as READ
/// statements do.
class ListDirectedInput {
 public:
  ListDirectedInput(std::string fn, std::string path, std::vector<std::string> lines, std::size_t first_line)
      : fn_(std::move(fn)), path_(std::move(path)), lines_(std::move(lines)), next_line_(first_line) {}

  struct Item {
    std::string text;
    std::size_t line;  ///< 0-based line it came from
  };

  /// The next `count` items (repeat counts r*c expanded, quotes stripped).
  std::vector<Item> read(std::size_t count, const std::string& what) {
    std::vector<Item> items;
    while (items.size() < count) {
      if (next_line_ >= lines_.size()) {
        throw InvalidInput(fn_ + ": " + path_ + ": the file ends after " + std::to_string(items.size()) + " of " +
                           std::to_string(count) + " values of " + what);
      }
      const std::size_t lineno = next_line_++;
      std::string line = lines_[lineno];
      for (char& c : line) {
        if (c == ',' || c == '\t') c = ' ';
      }
      std::istringstream is(line);
      std::string tok;
      while (items.size() < count && is >> tok) {
        if (tok.find('/') != std::string::npos) {
          throw InvalidInput(fn_ + ": " + path_ + ": line " + std::to_string(lineno + 1) +
                             ": a '/' (end of list-directed input) is not supported");
        }
        std::size_t repeat = 1;
        const auto star = tok.find('*');
        if (star != std::string::npos) {
          const std::string r = tok.substr(0, star);
          char* end = nullptr;
          const long n = std::strtol(r.c_str(), &end, 10);
          if (r.empty() || *end != '\0' || n < 1 || star + 1 == tok.size()) {
            throw InvalidInput(fn_ + ": " + path_ + ": line " + std::to_string(lineno + 1) + ": bad repeat item '" +
                               tok + "' in " + what);
          }
          repeat = static_cast<std::size_t>(n);
          tok = tok.substr(star + 1);
        }
        if (tok.size() >= 2 && (tok.front() == '\'' || tok.front() == '"') && tok.back() == tok.front()) {
          tok = tok.substr(1, tok.size() - 2);
        }
        for (std::size_t r = 0; r < repeat; ++r) items.push_back({tok, lineno});
      }
    }
    if (items.size() > count) items.resize(count);  // a repeat item may overshoot; Fortran would too
    return items;
  }

  double real(const Item& item, const std::string& what) const {
    double v = 0;
    if (!parse_fortran_real(item.text, &v)) {
      throw InvalidInput(fn_ + ": " + path_ + ": line " + std::to_string(item.line + 1) + ": '" + item.text +
                         "' is not a number (" + what + ")");
    }
    return v;
  }

  int integer(const Item& item, const std::string& what) const {
    const std::string& tok = item.text;
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(tok.c_str(), &end, 10);
    if (tok.empty() || *end != '\0' || errno == ERANGE || v < -1000000 || v > 1000000) {
      throw InvalidInput(fn_ + ": " + path_ + ": line " + std::to_string(item.line + 1) + ": '" + tok +
                         "' is not an integer (" + what + ")");
    }
    return static_cast<int>(v);
  }

  char character(const Item& item, const std::string& what) const {
    if (item.text.empty()) {
      throw InvalidInput(fn_ + ": " + path_ + ": line " + std::to_string(item.line + 1) + ": empty value for " + what);
    }
    return static_cast<char>(std::toupper(static_cast<unsigned char>(item.text[0])));
  }

  /// rows x cols values read row by row: ((M(I,J), J = 1,cols), I = 1,rows).
  Eigen::MatrixXd matrix_by_rows(int rows, int cols, const std::string& name) {
    Eigen::MatrixXd M(rows, cols);
    if (rows == 0 || cols == 0) return M;
    const auto items = read(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols), name);
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) {
        M(i, j) = real(items[static_cast<std::size_t>(i) * cols + j], name + "(" + std::to_string(i) + "," +
                                                                         std::to_string(j) + ")");
      }
    }
    return M;
  }

 private:
  std::string fn_, path_;
  std::vector<std::string> lines_;
  std::size_t next_line_;
};

void require_positive(const std::string& fn, const std::string& path, const char* name, int v) {
  if (v < 1) throw InvalidInput(fn + ": " + path + ": " + name + " = " + std::to_string(v) + ", expected >= 1");
}

std::string title_routine(const std::vector<std::string>& lines) {
  return lines.empty() ? std::string() : first_word(lines[0]);
}

}  // namespace

SlicotReductionExample read_slicot_reduction_example(const std::string& path) {
  const std::string fn = "read_slicot_reduction_example";
  std::vector<std::string> lines = read_lines(fn, path);
  SlicotReductionExample ex;
  ex.routine = title_routine(lines);
  ex.title = lines.empty() ? std::string() : trim(lines[0]);
  const std::string& r = ex.routine;
  const bool has_alpha = r == "AB09MD" || r == "AB09ND";
  const bool has_tol2 = r == "AB09BD" || r == "AB09ND";
  if (r != "AB09AD" && r != "AB09BD" && r != "AB09MD" && r != "AB09ND") {
    throw InvalidInput(fn + ": " + path + ": the title names routine '" + r +
                       "', expected AB09AD, AB09BD, AB09MD or AB09ND");
  }
  ex.has_d = has_tol2;  // the programs that take TOL2 (BD, ND) also read D

  ListDirectedInput in(fn, path, std::move(lines), 1);
  const std::size_t nscalars = 4 + (has_alpha ? 1 : 0) + 1 + (has_tol2 ? 1 : 0) + 4;
  const auto s = in.read(nscalars, "the parameter line");
  std::size_t k = 0;
  const int n = in.integer(s[k++], "N");
  const int m = in.integer(s[k++], "M");
  const int p = in.integer(s[k++], "P");
  ex.nr = in.integer(s[k++], "NR");
  if (has_alpha) ex.alpha = in.real(s[k++], "ALPHA");
  ex.tol1 = in.real(s[k++], has_tol2 ? "TOL1" : "TOL");
  if (has_tol2) ex.tol2 = in.real(s[k++], "TOL2");
  ex.dico = in.character(s[k++], "DICO");
  ex.job = in.character(s[k++], "JOB");
  ex.equil = in.character(s[k++], "EQUIL");
  ex.ordsel = in.character(s[k++], "ORDSEL");
  require_positive(fn, path, "N", n);
  require_positive(fn, path, "M", m);
  require_positive(fn, path, "P", p);

  ex.sys.A = in.matrix_by_rows(n, n, "A");
  ex.sys.B = in.matrix_by_rows(n, m, "B");
  ex.sys.C = in.matrix_by_rows(p, n, "C");
  ex.sys.D = ex.has_d ? in.matrix_by_rows(p, m, "D") : Eigen::MatrixXd::Zero(p, m);
  ex.sys.name = r + " example";
  ex.sys.validate(fn + ": " + path);
  return ex;
}

SlicotSB03MDExample read_slicot_sb03md_example(const std::string& path) {
  const std::string fn = "read_slicot_sb03md_example";
  std::vector<std::string> lines = read_lines(fn, path);
  if (title_routine(lines) != "SB03MD") {
    throw InvalidInput(fn + ": " + path + ": the title names routine '" + title_routine(lines) +
                       "', expected SB03MD");
  }
  SlicotSB03MDExample ex;
  ex.title = trim(lines[0]);
  ListDirectedInput in(fn, path, std::move(lines), 1);
  const auto s = in.read(5, "the parameter line N DICO FACT JOB TRANA");
  ex.n = in.integer(s[0], "N");
  ex.dico = in.character(s[1], "DICO");
  ex.fact = in.character(s[2], "FACT");
  ex.job = in.character(s[3], "JOB");
  ex.trana = in.character(s[4], "TRANA");
  require_positive(fn, path, "N", ex.n);
  ex.A = in.matrix_by_rows(ex.n, ex.n, "A");
  if (ex.fact == 'F') ex.U = in.matrix_by_rows(ex.n, ex.n, "U");
  ex.C = in.matrix_by_rows(ex.n, ex.n, "C");
  return ex;
}

SlicotSB03ODExample read_slicot_sb03od_example(const std::string& path) {
  const std::string fn = "read_slicot_sb03od_example";
  std::vector<std::string> lines = read_lines(fn, path);
  if (title_routine(lines) != "SB03OD") {
    throw InvalidInput(fn + ": " + path + ": the title names routine '" + title_routine(lines) +
                       "', expected SB03OD");
  }
  SlicotSB03ODExample ex;
  ex.title = trim(lines[0]);
  ListDirectedInput in(fn, path, std::move(lines), 1);
  const auto s = in.read(5, "the parameter line N M DICO FACT TRANS");
  ex.n = in.integer(s[0], "N");
  ex.m = in.integer(s[1], "M");
  ex.dico = in.character(s[2], "DICO");
  ex.fact = in.character(s[3], "FACT");
  ex.trans = in.character(s[4], "TRANS");
  require_positive(fn, path, "N", ex.n);
  require_positive(fn, path, "M", ex.m);
  ex.A = in.matrix_by_rows(ex.n, ex.n, "A");
  if (ex.fact == 'F') ex.Q = in.matrix_by_rows(ex.n, ex.n, "Q");
  ex.B = ex.trans == 'N' ? in.matrix_by_rows(ex.m, ex.n, "B") : in.matrix_by_rows(ex.n, ex.m, "B");
  return ex;
}

// ---------------------------------------------------------------------------

std::vector<double> SlicotResultFile::Block::flat() const {
  std::vector<double> all;
  for (const auto& l : lines) all.insert(all.end(), l.begin(), l.end());
  return all;
}

const SlicotResultFile::Block* SlicotResultFile::find_block(const std::string& part) const {
  for (const auto& b : blocks) {
    if (b.heading.find(part) != std::string::npos) return &b;
  }
  return nullptr;
}

std::optional<double> SlicotResultFile::find_scalar(const std::string& part) const {
  for (const auto& [text, value] : scalars) {
    if (text.find(part) != std::string::npos) return value;
  }
  return std::nullopt;
}

SlicotResultFile read_slicot_result_file(const std::string& path) {
  const std::string fn = "read_slicot_result_file";
  const std::vector<std::string> lines = read_lines(fn, path);
  SlicotResultFile out;
  if (!lines.empty()) out.title = trim(lines[0]);
  SlicotResultFile::Block* current = nullptr;  // the block numeric lines attach to
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::string line = trim(lines[i]);
    if (line.empty()) {
      current = nullptr;
      continue;
    }
    if (line.find("***") != std::string::npos) {
      throw InvalidInput(fn + ": " + path + ": line " + std::to_string(i + 1) +
                         " has an overflowed F8.4 field (********): " + line);
    }
    // A line of numbers only?
    std::istringstream is(line);
    std::vector<double> nums;
    std::string tok;
    bool numeric = true;
    while (is >> tok) {
      double v = 0;
      if (!parse_fortran_real(tok, &v)) {
        numeric = false;
        break;
      }
      nums.push_back(v);
    }
    if (numeric) {
      if (current == nullptr) {
        throw InvalidInput(fn + ": " + path + ": line " + std::to_string(i + 1) +
                           " holds numbers under no heading: " + line);
      }
      current->lines.push_back(std::move(nums));
      continue;
    }
    // "text = number"?
    const auto eq = line.rfind('=');
    if (eq != std::string::npos) {
      double v = 0;
      const std::string rhs = trim(line.substr(eq + 1));
      if (parse_fortran_real(rhs, &v)) {
        out.scalars.emplace_back(trim(line.substr(0, eq)), v);
        current = nullptr;
        continue;
      }
    }
    out.blocks.push_back({line, {}});
    current = &out.blocks.back();
  }
  return out;
}

namespace {

void check_info(const std::string& fn, const std::string& path, const SlicotResultFile& f) {
  if (auto info = f.find_scalar("INFO on exit")) {
    throw InvalidInput(fn + ": " + path + ": the example program reported INFO = " +
                       std::to_string(static_cast<int>(*info)));
  }
}

/// Reshapes a block's numbers, in the order printed (row by row), to rows x cols.
Eigen::MatrixXd block_matrix(const std::string& fn, const std::string& path, const SlicotResultFile::Block& b,
                             Eigen::Index rows, Eigen::Index cols) {
  const std::vector<double> v = b.flat();
  if (static_cast<Eigen::Index>(v.size()) != rows * cols) {
    throw InvalidInput(fn + ": " + path + ": \"" + b.heading + "\" has " + std::to_string(v.size()) +
                       " numbers, expected " + std::to_string(rows) + " x " + std::to_string(cols));
  }
  Eigen::MatrixXd M(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i) {
    for (Eigen::Index j = 0; j < cols; ++j) M(i, j) = v[static_cast<std::size_t>(i * cols + j)];
  }
  return M;
}

const SlicotResultFile::Block& require_block(const std::string& fn, const std::string& path,
                                             const SlicotResultFile& f, const std::string& part) {
  const auto* b = f.find_block(part);
  if (b == nullptr) throw InvalidInput(fn + ": " + path + ": no section headed \"..." + part + "...\"");
  return *b;
}

}  // namespace

SlicotReductionResult read_slicot_reduction_result(const std::string& path) {
  const std::string fn = "read_slicot_reduction_result";
  const SlicotResultFile f = read_slicot_result_file(path);
  check_info(fn, path, f);
  SlicotReductionResult r;
  r.routine = first_word(f.title);
  const auto order = f.find_scalar("order of reduced model");
  if (!order) throw InvalidInput(fn + ": " + path + ": no line \"The order of reduced model = ...\"");
  r.order = static_cast<int>(*order);
  const std::vector<double> hsv = require_block(fn, path, f, "Hankel singular values").flat();
  r.hsv = Eigen::Map<const Eigen::VectorXd>(hsv.data(), static_cast<Eigen::Index>(hsv.size()));

  const Eigen::Index nr = r.order;
  Eigen::Index m = -1, p = -1;
  if (nr > 0) {
    r.Ar = block_matrix(fn, path, require_block(fn, path, f, "matrix Ar"), nr, nr);
    const auto& bb = require_block(fn, path, f, "matrix Br");
    const auto& cb = require_block(fn, path, f, "matrix Cr");
    const auto nb = static_cast<Eigen::Index>(bb.flat().size());
    const auto nc = static_cast<Eigen::Index>(cb.flat().size());
    if (nb % nr != 0 || nc % nr != 0 || nb == 0 || nc == 0) {
      throw InvalidInput(fn + ": " + path + ": Br has " + std::to_string(nb) + " and Cr " + std::to_string(nc) +
                         " numbers, not multiples of the order " + std::to_string(nr));
    }
    m = nb / nr;
    p = nc / nr;
    r.Br = block_matrix(fn, path, bb, nr, m);
    r.Cr = block_matrix(fn, path, cb, p, nr);
  }
  if (const auto* db = f.find_block("matrix Dr")) {
    if (m < 0) {  // order 0: only Dr was printed; one line per row when M <= 20
      p = static_cast<Eigen::Index>(db->lines.size());
      m = p > 0 ? static_cast<Eigen::Index>(db->lines[0].size()) : 0;
    }
    r.Dr = block_matrix(fn, path, *db, p, m);
  }
  return r;
}

SlicotLyapunovResult read_slicot_lyapunov_result(const std::string& path) {
  const std::string fn = "read_slicot_lyapunov_result";
  const SlicotResultFile f = read_slicot_result_file(path);
  check_info(fn, path, f);
  SlicotLyapunovResult r;
  r.routine = first_word(f.title);
  if (r.routine != "SB03MD" && r.routine != "SB03OD") {
    throw InvalidInput(fn + ": " + path + ": the title names routine '" + r.routine + "', expected SB03MD or SB03OD");
  }
  const auto scale = f.find_scalar("Scaling factor");
  if (!scale) throw InvalidInput(fn + ": " + path + ": no line \"Scaling factor = ...\"");
  r.scale = *scale;
  r.sep = f.find_scalar("Estimated separation");
  r.ferr = f.find_scalar("Estimated forward error bound");

  if (const auto* xb = f.find_block("solution matrix X")) {
    const auto total = static_cast<Eigen::Index>(xb->flat().size());
    const auto n = static_cast<Eigen::Index>(std::llround(std::sqrt(static_cast<double>(total))));
    if (n * n != total || n == 0) {
      throw InvalidInput(fn + ": " + path + ": \"" + xb->heading + "\" has " + std::to_string(total) +
                         " numbers, not a square matrix");
    }
    Eigen::MatrixXd X = block_matrix(fn, path, *xb, n, n);
    // TSB03OD prints line j = column j of X; TSB03MD prints line i = row i.
    if (r.routine == "SB03OD") X.transposeInPlace();
    r.X = std::move(X);
  }
  if (const auto* ub = f.find_block("Cholesky factor U")) {
    const std::vector<double> v = ub->flat();
    Eigen::Index n = 0;
    while (n * (n + 1) / 2 < static_cast<Eigen::Index>(v.size())) ++n;
    if (n * (n + 1) / 2 != static_cast<Eigen::Index>(v.size()) || n == 0) {
      throw InvalidInput(fn + ": " + path + ": \"" + ub->heading + "\" has " + std::to_string(v.size()) +
                         " numbers, not a triangle n(n+1)/2");
    }
    // Printed line j holds (U(i,j), i = 0..j): the lower triangle of U', row by row.
    Eigen::MatrixXd U = Eigen::MatrixXd::Zero(n, n);
    std::size_t k = 0;
    for (Eigen::Index j = 0; j < n; ++j) {
      for (Eigen::Index i = 0; i <= j; ++i) U(i, j) = v[k++];
    }
    r.U = std::move(U);
  }
  if (!r.X && !r.U) throw InvalidInput(fn + ": " + path + ": neither a solution matrix X nor a Cholesky factor U");
  return r;
}

SlicotSB02MDExample read_slicot_sb02md_example(const std::string& path) {
  const std::string fn = "read_slicot_sb02md_example";
  std::vector<std::string> lines = read_lines(fn, path);
  if (title_routine(lines) != "SB02MD") {
    throw InvalidInput(fn + ": " + path + ": the title names routine '" + title_routine(lines) +
                       "', expected SB02MD");
  }
  SlicotSB02MDExample ex;
  ex.title = trim(lines[0]);
  ListDirectedInput in(fn, path, std::move(lines), 1);
  const auto s = in.read(6, "the parameter line N DICO HINV UPLO SCAL SORT");
  ex.n = in.integer(s[0], "N");
  ex.dico = in.character(s[1], "DICO");
  ex.hinv = in.character(s[2], "HINV");
  ex.uplo = in.character(s[3], "UPLO");
  ex.scal = in.character(s[4], "SCAL");
  ex.sort = in.character(s[5], "SORT");
  require_positive(fn, path, "N", ex.n);
  // TSB02MD reads A, then Q, then G.
  ex.A = in.matrix_by_rows(ex.n, ex.n, "A");
  ex.Q = in.matrix_by_rows(ex.n, ex.n, "Q");
  ex.G = in.matrix_by_rows(ex.n, ex.n, "G");
  return ex;
}

SlicotSB02ODExample read_slicot_sb02od_example(const std::string& path) {
  const std::string fn = "read_slicot_sb02od_example";
  std::vector<std::string> lines = read_lines(fn, path);
  if (title_routine(lines) != "SB02OD") {
    throw InvalidInput(fn + ": " + path + ": the title names routine '" + title_routine(lines) +
                       "', expected SB02OD");
  }
  SlicotSB02ODExample ex;
  ex.title = trim(lines[0]);
  ListDirectedInput in(fn, path, std::move(lines), 1);
  const auto s = in.read(10, "the parameter line N M P TOL DICO JOBB FACT UPLO JOBL SORT");
  ex.n = in.integer(s[0], "N");
  ex.m = in.integer(s[1], "M");
  ex.p = in.integer(s[2], "P");
  ex.tol = in.real(s[3], "TOL");
  ex.dico = in.character(s[4], "DICO");
  ex.jobb = in.character(s[5], "JOBB");
  ex.fact = in.character(s[6], "FACT");
  ex.uplo = in.character(s[7], "UPLO");
  ex.jobl = in.character(s[8], "JOBL");
  ex.sort = in.character(s[9], "SORT");
  require_positive(fn, path, "N", ex.n);
  require_positive(fn, path, "M", ex.m);
  if (ex.jobb != 'B') {
    throw InvalidInput(fn + ": " + path + ": JOBB = '" + std::string(1, ex.jobb) +
                       "' (G given) is not supported, expected 'B'");
  }
  ex.A = in.matrix_by_rows(ex.n, ex.n, "A");
  ex.B = in.matrix_by_rows(ex.n, ex.m, "B");
  if (ex.fact == 'N' || ex.fact == 'D') {
    ex.Q = in.matrix_by_rows(ex.n, ex.n, "Q");
  } else {
    require_positive(fn, path, "P", ex.p);
    ex.C = in.matrix_by_rows(ex.p, ex.n, "C");
    ex.Q = ex.C->transpose() * *ex.C;
  }
  if (ex.fact == 'N' || ex.fact == 'C') {
    ex.R = in.matrix_by_rows(ex.m, ex.m, "R");
  } else {
    require_positive(fn, path, "P", ex.p);
    ex.D = in.matrix_by_rows(ex.p, ex.m, "D");
    ex.R = ex.D->transpose() * *ex.D;
  }
  if (ex.jobl == 'N') ex.L = in.matrix_by_rows(ex.n, ex.m, "L");
  return ex;
}

SlicotRiccatiResult read_slicot_riccati_result(const std::string& path) {
  const std::string fn = "read_slicot_riccati_result";
  const SlicotResultFile f = read_slicot_result_file(path);
  check_info(fn, path, f);
  SlicotRiccatiResult r;
  r.routine = first_word(f.title);
  if (r.routine != "SB02MD" && r.routine != "SB02OD") {
    throw InvalidInput(fn + ": " + path + ": the title names routine '" + r.routine + "', expected SB02MD or SB02OD");
  }
  r.rcond = f.find_scalar("RCOND");
  const auto& xb = require_block(fn, path, f, "solution matrix X");
  const auto total = static_cast<Eigen::Index>(xb.flat().size());
  const auto n = static_cast<Eigen::Index>(std::llround(std::sqrt(static_cast<double>(total))));
  if (n * n != total || n == 0) {
    throw InvalidInput(fn + ": " + path + ": \"" + xb.heading + "\" has " + std::to_string(total) +
                       " numbers, not a square matrix");
  }
  r.X = block_matrix(fn, path, xb, n, n);  // TSB02MD / TSB02OD print X row by row
  return r;
}

CarexExample read_carex_example(int example) {
  const std::string fn = "read_carex_example";
  struct Layout {
    int n, m, p;
    const char* name;
  };
  Layout layout{};
  switch (example) {
    case 3: layout = {4, 2, 0, "CAREX 1.3 (Beale/Shafai 1989: L-1011 aircraft)"}; break;
    case 4: layout = {8, 2, 0, "CAREX 1.4 (Bhattacharyya et al. 1983: binary distillation column)"}; break;
    case 5: layout = {9, 3, 0, "CAREX 1.5 (Patnaik et al. 1980: tubular ammonia reactor)"}; break;
    case 6: layout = {30, 3, 5, "CAREX 1.6 (Davison/Gesing 1978: J-100 jet engine)"}; break;
    default:
      throw InvalidInput(fn + ": example 1." + std::to_string(example) +
                         " has no data file reader, expected 3, 4, 5 or 6");
  }
  const std::string path = data_path("slicot/benchmark_data/BB0110" + std::to_string(example) + ".dat");
  ListDirectedInput in(fn, path, read_lines(fn, path), 0);  // no title line
  CarexExample ex;
  ex.name = layout.name;
  const int n = layout.n;
  ex.A = in.matrix_by_rows(n, n, "A");
  ex.B = in.matrix_by_rows(n, layout.m, "B");
  ex.G = ex.B * ex.B.transpose();  // R = I
  if (example <= 4) {
    // BB01AD packs the lower triangle (MA02DD 'Lower'); mirror it the same way.
    const Eigen::MatrixXd Q0 = in.matrix_by_rows(n, n, "Q");
    ex.Q = Q0.triangularView<Eigen::Lower>();
    ex.Q.triangularView<Eigen::StrictlyUpper>() = Q0.transpose().triangularView<Eigen::StrictlyUpper>();
  } else if (example == 5) {
    ex.Q = Eigen::MatrixXd::Identity(n, n);
  } else {
    ex.C = in.matrix_by_rows(layout.p, n, "C");
    ex.Q = ex.C->transpose() * *ex.C;
  }
  return ex;
}

ase::ModelFile load_niconet(const std::string& name) {
  return ase::read_model_file(data_path("niconet/" + name + ".mat"));
}

}  // namespace ase::test
