// Tests of the model file readers and writers (io/json.h, io/mat.h,
// io/model_file.h) and of the reference-data readers in test_data.h.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <regex>
#include <string>
#include <vector>

#include <unistd.h>
#include <zlib.h>

#include "core/errors.h"
#include "io/family_file.h"
#include "io/json.h"
#include "io/mat.h"
#include "io/model_file.h"
#include "core/state_space.h"
#include "support/test_data.h"

namespace {

namespace fs = std::filesystem;
using ase::InvalidInput;
using nlohmann::json;

// ---------------------------------------------------------------------------
// Helpers

/// Success when f() throws ase::InvalidInput whose message matches `pattern`
/// (ECMAScript regex, searched anywhere in the message).
template <class F>
::testing::AssertionResult ThrowsInvalidInput(F&& f, const std::string& pattern) {
  try {
    f();
  } catch (const InvalidInput& e) {
    if (std::regex_search(e.what(), std::regex(pattern))) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "message \"" << e.what() << "\" does not match /" << pattern << "/";
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "threw a non-InvalidInput exception: " << e.what();
  }
  return ::testing::AssertionFailure() << "did not throw (expected /" << pattern << "/)";
}

std::string re_escape(const std::string& s) {
  static const std::regex special(R"([.^$|()\[\]{}*+?\\])");
  return std::regex_replace(s, special, R"(\$&)");
}

bool bit_identical(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 || std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0);
}

/// A fresh folder under the system temp directory, removed with its contents.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    for (int attempt = 0;; ++attempt) {
      path_ = fs::temp_directory_path() /
              ("ase_io_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
      if (fs::create_directory(path_)) break;
      if (attempt > 1000) throw std::runtime_error("TempDir: cannot create a fresh folder");
    }
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

/// Random doubles spanning the whole exponent range (normal and subnormal),
/// plus values whose decimal form is tricky.
Eigen::MatrixXd tricky_matrix(std::mt19937& gen, int rows, int cols) {
  std::uniform_real_distribution<double> mant(-1.0, 1.0);
  std::uniform_int_distribution<int> expo(-1074, 1023);
  Eigen::MatrixXd M(rows, cols);
  for (int j = 0; j < cols; ++j) {
    for (int i = 0; i < rows; ++i) M(i, j) = std::ldexp(mant(gen), expo(gen));
  }
  const double specials[] = {0.1, 1.0 / 3.0, -0.0, 5e-324, std::numeric_limits<double>::max(),
                             std::numeric_limits<double>::min(), 2.0 / 3.0, 1e21, 123456789012345678.0, -2.5};
  for (std::size_t k = 0; k < sizeof(specials) / sizeof(specials[0]) && k < static_cast<std::size_t>(M.size()); ++k) {
    M.data()[k] = specials[k];
  }
  return M;
}

ase::StateSpace small_model() {
  Eigen::MatrixXd A(3, 3), B(3, 2), C(1, 3), D(1, 2);
  A << -1, 2, 0, 0, -3, 1, 0.5, 0, -4;
  B << 1, 0, 0, 1, 1, 1;
  C << 1, 0, -1;
  D << 0.25, 0;
  return ase::make_state_space(A, B, C, D);
}

/// A document with the given state_space object text.
std::string doc_with(const std::string& state_space) {
  return R"({"format": "ase-model/1", "name": "t", "time_unit": "s", "state_space": )" + state_space + "}";
}

const char* kSmallStateSpace = R"({"A": [[-1, 0], [0, -2]], "B": [[1], [1]], "C": [[1, 1]]})";

// ---------------------------------------------------------------------------
// A minimal MAT v5 writer, to exercise classes write_mat_variables never
// writes (integer, logical, single, sparse, complex, char, 3-D). Layout from
// The MathWorks, "MAT-File Format" (matfile_format.pdf), ch. 1: 128-byte
// header, then miMATRIX elements of 8-byte-aligned tagged sub-elements
// (array flags, dimensions, name, real part [, imaginary part]; sparse: ir,
// jc, pr).
class Mat5Writer {
 public:
  enum : std::uint32_t { miINT8 = 1, miUINT8 = 2, miINT16 = 3, miUINT16 = 4, miINT32 = 5, miUINT32 = 6,
                         miSINGLE = 7, miDOUBLE = 9, miINT64 = 12, miUINT64 = 13, miMATRIX = 14 };
  enum : std::uint32_t { mxCHAR = 4, mxSPARSE = 5, mxDOUBLE = 6, mxSINGLE = 7, mxINT16 = 10, mxUINT8 = 9,
                         mxUINT64 = 15 };
  enum : std::uint32_t { kComplex = 0x08, kLogical = 0x02 };

  template <class T>
  static std::string bytes(const std::vector<T>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }

  /// One sub-element: tag (type, byte count), data, padding to 8 bytes.
  static std::string element(std::uint32_t type, const std::string& data) {
    std::string out = bytes(std::vector<std::uint32_t>{type, static_cast<std::uint32_t>(data.size())}) + data;
    out.append((8 - out.size() % 8) % 8, '\0');
    return out;
  }

  /// Adds a variable: class, flags, dims, then the data sub-elements.
  void add(const std::string& name, std::uint32_t cls, std::uint32_t flags, const std::vector<std::int32_t>& dims,
           const std::vector<std::string>& parts, std::uint32_t nzmax = 0) {
    std::string body = element(miUINT32, bytes(std::vector<std::uint32_t>{cls | (flags << 8), nzmax}));
    body += element(miINT32, bytes(dims));
    body += element(miINT8, name);
    for (const auto& p : parts) body += p;
    body_ += element(miMATRIX, body);
  }

  void save(const std::string& path) const {
    std::string header = "MATLAB 5.0 MAT-file, written by ase io_test";
    header.resize(116, ' ');
    header.append(8, '\0');                        // subsystem data offset
    header += std::string("\x00\x01", 2);          // version 0x0100, little-endian
    header += "IM";                                // endian indicator 'MI' read little-endian
    std::ofstream out(path, std::ios::binary);
    out << header << body_;
  }

 private:
  std::string body_;
};

// ---------------------------------------------------------------------------
// Matrices as JSON

TEST(MatrixJson, WritesRowMajorNestedArrays) {
  Eigen::MatrixXd M(2, 3);
  M << 1, 2, 3, 4, 5, 6;
  EXPECT_EQ(ase::matrix_to_json(M), json::parse("[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]"));
  EXPECT_TRUE(bit_identical(ase::matrix_from_json(ase::matrix_to_json(M), "t"), M));
}

TEST(MatrixJson, AcceptsEmptyArrayAsEmptyMatrix) {
  const Eigen::MatrixXd M = ase::matrix_from_json(json::array(), "t");
  EXPECT_EQ(M.rows(), 0);
  EXPECT_EQ(M.cols(), 0);
  const Eigen::MatrixXd N = ase::matrix_from_json(json::parse("[[], []]"), "t");
  EXPECT_EQ(N.rows(), 2);
  EXPECT_EQ(N.cols(), 0);
  EXPECT_EQ(ase::matrix_to_json(Eigen::MatrixXd(0, 0)), json::array());
}

TEST(MatrixJson, AcceptsIntegerEntries) {
  const Eigen::MatrixXd M = ase::matrix_from_json(json::parse("[[1, -2], [3000000000, 0.5]]"), "t");
  EXPECT_EQ(M(0, 1), -2.0);
  EXPECT_EQ(M(1, 0), 3e9);
}

TEST(MatrixJson, RejectsOneDimensionalArray) {
  EXPECT_TRUE(ThrowsInvalidInput([] { ase::matrix_from_json(json::parse("[1, 2, 3]"), "ctx: B"); },
                                 R"(^ctx: B is a 1-D array of numbers.*\[\[1, 2, 3\]\])"));
}

TEST(MatrixJson, RejectsNonArrayValues) {
  EXPECT_TRUE(ThrowsInvalidInput([] { ase::matrix_from_json(json::parse(R"({"a": 1})"), "ctx: A"); },
                                 "^ctx: A is an object, expected an array of rows"));
  EXPECT_TRUE(ThrowsInvalidInput([] { ase::matrix_from_json(json::parse("[[1], 2]"), "ctx: A"); },
                                 "^ctx: A: row 1 is a number, expected an array"));
}

TEST(MatrixJson, RejectsRaggedMatrixRows) {
  EXPECT_TRUE(ThrowsInvalidInput([] { ase::matrix_from_json(json::parse("[[1, 2], [3, 4], [5]]"), "ctx: A"); },
                                 "^ctx: A: row 2 has 1 entries, row 0 has 2"));
}

TEST(MatrixJson, RejectsNonNumericEntriesNamingRowAndColumn) {
  EXPECT_TRUE(ThrowsInvalidInput([] { ase::matrix_from_json(json::parse(R"([[1, 2], [3, "NaN"]])"), "ctx: A"); },
                                 R"(^ctx: A: entry \(1,1\) is the string "NaN", expected a finite number)"));
  EXPECT_TRUE(ThrowsInvalidInput([] { ase::matrix_from_json(json::parse("[[null, 2]]"), "ctx: A"); },
                                 R"(^ctx: A: entry \(0,0\) is null)"));
  EXPECT_TRUE(ThrowsInvalidInput([] { ase::matrix_from_json(json::parse("[[1, true]]"), "ctx: A"); },
                                 R"(^ctx: A: entry \(0,1\) is the boolean true)"));
}

TEST(MatrixJson, RejectsNonFiniteValuesBuiltInMemory) {
  json j = json::array({json::array({1.0, std::numeric_limits<double>::infinity()})});
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::matrix_from_json(j, "ctx: A"); }, R"(^ctx: A: entry \(0,1\) is not finite)"));
}

TEST(MatrixJson, RefusesToWriteNaN) {
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(2, 2);
  M(1, 0) = std::nan("");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::matrix_to_json(M); },
                                 R"(^matrix_to_json: entry \(1,0\) is NaN; JSON cannot hold it)"));
}

// ---------------------------------------------------------------------------
// State-space objects and documents

TEST(StateSpaceJson, WritesAllMatricesAndOmitsUnsetKinds) {
  const json j = ase::state_space_to_json(small_model());
  EXPECT_TRUE(j.contains("A") && j.contains("B") && j.contains("C") && j.contains("D"));
  EXPECT_FALSE(j.contains("state_kinds"));
  EXPECT_FALSE(j.contains("output_kind"));
  EXPECT_FALSE(j.contains("E"));
}

TEST(StateSpaceJson, RejectsInvalidModelOnWrite) {
  ase::StateSpace sys = small_model();
  sys.A(0, 0) = std::nan("");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::state_space_to_json(sys); }, R"(^state_space_to_json: A\(0,0\) is NaN)"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::model_to_json(sys); }, R"(^model_to_json: A\(0,0\) is NaN)"));
}

TEST(StateSpaceJson, RejectsDescriptorMatrixWhenCallerCannotTakeIt) {
  const json j = json::parse(R"({"A": [[-1]], "B": [[1]], "C": [[1]], "E": [[2]]})");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::state_space_from_json(j, "ctx"); },
                                 "^ctx: E \\(a descriptor matrix\\) is present, but a StateSpace cannot hold it"));
  std::optional<Eigen::MatrixXd> E;
  ase::state_space_from_json(j, "ctx", &E);
  ASSERT_TRUE(E.has_value());
  EXPECT_EQ((*E)(0, 0), 2.0);
}

TEST(StateSpaceJson, RequiresAnObject) {
  EXPECT_TRUE(ThrowsInvalidInput([] { ase::state_space_from_json(json::parse("[1]"), "ctx"); },
                                 "^ctx: the state_space object is an array, expected an object"));
}

TEST(ModelJson, DocumentCarriesFormatNameAndTimeUnit) {
  ase::StateSpace sys = small_model();
  sys.name = "wing";
  sys.time_unit = "ms";
  const json doc = ase::model_to_json(sys);
  EXPECT_EQ(doc.at("format"), "ase-model/1");
  EXPECT_EQ(doc.at("name"), "wing");
  EXPECT_EQ(doc.at("time_unit"), "ms");
  const ase::ModelFile back = ase::model_from_json(doc, "ctx");
  EXPECT_EQ(back.sys.name, "wing");
  EXPECT_EQ(back.sys.time_unit, "ms");
  EXPECT_FALSE(back.E.has_value());
}

TEST(ModelJson, PrettyPrintsOneMatrixRowPerLine) {
  const json doc = ase::model_to_json(small_model());
  const std::string text = ase::pretty_json(doc);
  EXPECT_NE(text.find("\n      [-1.0, 2.0, 0.0],\n      [0.0, -3.0, 1.0],\n      [0.5, 0.0, -4.0]\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\n  \"format\": \"ase-model/1\",\n"), std::string::npos) << text;
  EXPECT_EQ(json::parse(text), doc);
  EXPECT_EQ(ase::pretty_json(json::parse(R"({"e": {}, "l": [], "s": ["a", {"b": [1]}]})")),
            "{\n  \"e\": {},\n  \"l\": [],\n  \"s\": [\n    \"a\",\n    {\n      \"b\": [1]\n    }\n  ]\n}");
}

// ---------------------------------------------------------------------------
// JSON model files

TEST(JsonModelFile, RoundTripsDoublesBitExactly) {
  TempDir dir;
  std::mt19937 gen(20240611u);
  ase::StateSpace sys;
  sys.A = tricky_matrix(gen, 9, 9);
  sys.B = tricky_matrix(gen, 9, 4);
  sys.C = tricky_matrix(gen, 3, 9);
  sys.D = tricky_matrix(gen, 3, 4);
  sys.name = "tricky";
  const std::string path = dir.file("tricky.json");
  ase::write_model_file(path, sys);
  const ase::ModelFile back = ase::read_model_file(path);
  EXPECT_TRUE(bit_identical(back.sys.A, sys.A));
  EXPECT_TRUE(bit_identical(back.sys.B, sys.B));
  EXPECT_TRUE(bit_identical(back.sys.C, sys.C));
  EXPECT_TRUE(bit_identical(back.sys.D, sys.D));
  EXPECT_TRUE(std::signbit(back.sys.A.data()[2])) << "-0.0 must keep its sign";
  EXPECT_EQ(back.sys.name, "tricky");
  EXPECT_EQ(back.source, path);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

TEST(JsonModelFile, RoundTripsStateKindsAndOutputKind) {
  TempDir dir;
  ase::StateSpace sys = small_model();
  sys.state_kinds = {ase::StateKind::kDisplacement, ase::StateKind::kVelocity, ase::StateKind::kLag};
  sys.output_kind = ase::OutputKind::kAcceleration;
  sys.time_unit = "ms";
  const std::string path = dir.file("kinds.json");
  ase::write_model_file(path, sys);
  const ase::ModelFile back = ase::read_model_file(path);
  EXPECT_EQ(back.sys.state_kinds, sys.state_kinds);
  EXPECT_EQ(back.sys.output_kind, ase::OutputKind::kAcceleration);
  EXPECT_EQ(back.sys.time_unit, "ms");
}

// Found by tests/fuzz/fuzz_model_files (regressions/model_files/
// crash-format-is-a-number): a "format" that is not a string escaped from
// read_sparse_model_file as nlohmann's type_error. It is not a sparse model;
// read_model_file names the field.
TEST(JsonModelFile, AFormatThatIsNotAStringIsNamed) {
  TempDir dir;
  const std::string path = dir.file("number.json");
  write_text(path, "{\n  \"format\": 8830641219717}\n");
  EXPECT_FALSE(ase::read_sparse_model_file(path).has_value());
  try {
    ase::read_model_file(path);
    ADD_FAILURE() << "accepted";
  } catch (const ase::InvalidInput& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("format"));
  }
}

TEST(JsonModelFile, AcceptsAerodynamicLagAlias) {
  TempDir dir;
  const std::string path = dir.file("alias.json");
  write_text(path, doc_with(R"({"A": [[-1, 0], [0, -2]], "B": [[1], [1]], "C": [[1, 1]],
                               "state_kinds": ["aerodynamic_lag", "gust"], "output_kind": "velocity"})"));
  const ase::ModelFile m = ase::read_model_file(path);
  EXPECT_EQ(m.sys.state_kinds, (std::vector<ase::StateKind>{ase::StateKind::kLag, ase::StateKind::kGust}));
  EXPECT_EQ(m.sys.output_kind, ase::OutputKind::kVelocity);
}

TEST(JsonModelFile, OmittedDIsZero) {
  TempDir dir;
  const std::string path = dir.file("nod.json");
  write_text(path, doc_with(R"({"A": [[-1, 0], [0, -2]], "B": [[1, 0], [0, 1]], "C": [[1, 1], [0, 1], [1, 0]]})"));
  const ase::ModelFile m = ase::read_model_file(path);
  EXPECT_EQ(m.sys.D.rows(), 3);
  EXPECT_EQ(m.sys.D.cols(), 2);
  EXPECT_TRUE(m.sys.D.isZero(0.0));
  EXPECT_TRUE(m.sys.state_kinds.empty());
  EXPECT_EQ(m.sys.output_kind, ase::OutputKind::kUnspecified);
  EXPECT_EQ(m.sys.name, "t");
}

TEST(JsonModelFile, UsesFileStemWhenNameIsAbsentAndSecondsByDefault) {
  TempDir dir;
  const std::string path = dir.file("plant-7.json");
  write_text(path, std::string(R"({"format": "ase-model/1", "state_space": )") + kSmallStateSpace + "}");
  const ase::ModelFile m = ase::read_model_file(path);
  EXPECT_EQ(m.sys.name, "plant-7");
  EXPECT_EQ(m.sys.time_unit, "s");
}

TEST(JsonModelFile, ReadsDescriptorMatrixE) {
  TempDir dir;
  const std::string path = dir.file("desc.json");
  write_text(path, doc_with(R"({"A": [[-1, 0], [0, -2]], "B": [[1], [1]], "C": [[1, 1]], "E": [[2, 0], [0, 1]]})"));
  const ase::ModelFile m = ase::read_model_file(path);
  ASSERT_TRUE(m.E.has_value());
  EXPECT_EQ((*m.E)(0, 0), 2.0);
  EXPECT_EQ((*m.E)(1, 1), 1.0);
}

TEST(JsonModelFile, RejectsDescriptorMatrixOfWrongSize) {
  TempDir dir;
  const std::string path = dir.file("desc.json");
  write_text(path, doc_with(R"({"A": [[-1, 0], [0, -2]], "B": [[1], [1]], "C": [[1, 1]], "E": [[1]]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "^read_model_file: " + re_escape(path) + ": state_space\\.E is 1 x 1, expected 2 x 2"));
}

TEST(JsonModelFile, IgnoresMetadata) {
  TempDir dir;
  const std::string path = dir.file("meta.json");
  write_text(path, std::string(R"({"format": "ase-model/1", "metadata": {"tool": "x", "n": [1, 2]}, "state_space": )") +
                       kSmallStateSpace + "}");
  EXPECT_EQ(ase::read_model_file(path).sys.n(), 2);
}

TEST(JsonModelFile, RejectsMalformedJsonWithPathAndParseError) {
  TempDir dir;
  const std::string path = dir.file("broken.json");
  write_text(path, "{\"format\": \"ase-model/1\",\n \"state_space\": {\"A\": [[1, 2,]]}}");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "^read_model_file: " + re_escape(path) +
                                     ": malformed JSON: .*parse error at line 2, column \\d+"));
}

TEST(JsonModelFile, RejectsEmptyFile) {
  TempDir dir;
  const std::string path = dir.file("empty.json");
  write_text(path, "");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); }, ": malformed JSON: .*parse error"));
}

TEST(JsonModelFile, RejectsOutOfRangeNumber) {
  TempDir dir;
  const std::string path = dir.file("huge.json");
  write_text(path, doc_with(R"({"A": [[1e999]], "B": [[1]], "C": [[1]]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); }, ": malformed JSON: .*number overflow.*1e999"));
}

TEST(JsonModelFile, RejectsDuplicateKeys) {
  TempDir dir;
  const std::string path = dir.file("dup.json");
  write_text(path, doc_with(R"({"A": [[-1]], "B": [[1]], "C": [[1]], "A": [[-2]]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); }, R"(: malformed JSON: duplicate key "A")"));
}

TEST(JsonModelFile, RejectsRaggedMatrixRows) {
  TempDir dir;
  const std::string path = dir.file("ragged.json");
  write_text(path, doc_with(R"({"A": [[-1, 0], [0]], "B": [[1], [1]], "C": [[1, 1]]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "^read_model_file: " + re_escape(path) +
                                     ": state_space\\.A: row 1 has 1 entries, row 0 has 2"));
}

TEST(JsonModelFile, RejectsNaNStringEntryNamingIt) {
  TempDir dir;
  const std::string path = dir.file("nan.json");
  write_text(path, doc_with(R"({"A": [[-1, 0], [0, -2]], "B": [[1], ["NaN"]], "C": [[1, 1]]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "^read_model_file: " + re_escape(path) +
                                     R"(: state_space\.B: entry \(1,0\) is the string "NaN", expected a finite number)"));
}

TEST(JsonModelFile, RejectsNullEntryNamingIt) {
  TempDir dir;
  const std::string path = dir.file("null.json");
  write_text(path, doc_with(R"({"A": [[-1, 0], [0, -2]], "B": [[1], [1]], "C": [[1, null]]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); }, R"(state_space\.C: entry \(0,1\) is null)"));
}

TEST(JsonModelFile, RejectsMismatchedShapes) {
  TempDir dir;
  const std::string path = dir.file("shape.json");
  write_text(path, doc_with(R"({"A": [[-1, 0, 0], [0, -2, 0], [0, 0, -3]], "B": [[1], [1]], "C": [[1, 1, 1]]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "^read_model_file: " + re_escape(path) + ": B has 2 rows, A has 3"));
  const std::string path2 = dir.file("shape2.json");
  write_text(path2, doc_with(R"({"A": [[-1, 0], [0, -2]], "B": [[1], [1]], "C": [[1, 1]], "D": [[0, 0]]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path2); }, ": D is 1 x 2, expected 1 x 1"));
}

TEST(JsonModelFile, RejectsUnknownStateKind) {
  TempDir dir;
  const std::string path = dir.file("kind.json");
  write_text(path, doc_with(R"({"A": [[-1, 0], [0, -2]], "B": [[1], [1]], "C": [[1, 1]],
                               "state_kinds": ["displacement", "speed"]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "^read_model_file: " + re_escape(path) +
                                     ": state_space\\.state_kinds\\[1\\]: parse_state_kind: unknown state kind 'speed'"));
}

TEST(JsonModelFile, RejectsNonStringStateKind) {
  TempDir dir;
  const std::string path = dir.file("kind.json");
  write_text(path, doc_with(R"({"A": [[-1]], "B": [[1]], "C": [[1]], "state_kinds": [1]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "state_kinds\\[0\\] is a number, expected a string"));
}

TEST(JsonModelFile, RejectsWrongNumberOfStateKinds) {
  TempDir dir;
  const std::string path = dir.file("count.json");
  write_text(path, doc_with(R"({"A": [[-1, 0], [0, -2]], "B": [[1], [1]], "C": [[1, 1]],
                               "state_kinds": ["displacement", "velocity", "lag"]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "^read_model_file: " + re_escape(path) + ": 3 state kinds given for 2 states"));
}

TEST(JsonModelFile, RejectsUnknownOutputKind) {
  TempDir dir;
  const std::string path = dir.file("out.json");
  write_text(path, doc_with(R"({"A": [[-1]], "B": [[1]], "C": [[1]], "output_kind": "jerk"})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "state_space\\.output_kind: parse_output_kind: unknown output kind 'jerk'"));
}

TEST(JsonModelFile, RejectsMissingOrWrongFormatTag) {
  TempDir dir;
  const std::string none = dir.file("none.json");
  write_text(none, std::string(R"({"state_space": )") + kSmallStateSpace + "}");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(none); },
                                 R"(: "format" is missing \(expected "ase-model/1"\))"));
  const std::string wrong = dir.file("wrong.json");
  write_text(wrong, std::string(R"({"format": "ase-model/2", "state_space": )") + kSmallStateSpace + "}");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(wrong); },
                                 R"(: "format" is the string "ase-model/2", expected "ase-model/1")"));
}

TEST(JsonModelFile, RejectsUnknownKeys) {
  TempDir dir;
  const std::string top = dir.file("top.json");
  write_text(top, std::string(R"({"format": "ase-model/1", "nmae": "x", "state_space": )") + kSmallStateSpace + "}");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(top); }, R"(: unknown key "nmae" in the document)"));
  const std::string inner = dir.file("inner.json");
  write_text(inner, doc_with(R"({"A": [[-1]], "B": [[1]], "C": [[1]], "state_kind": ["velocity"]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(inner); },
                                 R"(: unknown key "state_kind" in "state_space")"));
}

TEST(JsonModelFile, RequiresAAndBAndC) {
  TempDir dir;
  const std::string path = dir.file("noc.json");
  write_text(path, doc_with(R"({"A": [[-1]], "B": [[1]]})"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); }, R"(: state_space\.C is missing)"));
  const std::string path2 = dir.file("noss.json");
  write_text(path2, R"({"format": "ase-model/1"})");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path2); }, R"(: "state_space" is missing)"));
}

TEST(JsonModelFile, RejectsNonStringNameAndEmptyTimeUnit) {
  TempDir dir;
  const std::string path = dir.file("name.json");
  write_text(path, std::string(R"({"format": "ase-model/1", "name": 3, "state_space": )") + kSmallStateSpace + "}");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); }, R"(: "name" is a number, expected a string)"));
  const std::string path2 = dir.file("tu.json");
  write_text(path2, std::string(R"({"format": "ase-model/1", "time_unit": "", "state_space": )") + kSmallStateSpace + "}");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path2); }, R"(: "time_unit" is the string "")"));
}

// ---------------------------------------------------------------------------
// Dispatch and missing files

TEST(ModelFile, RejectsUnknownExtension) {
  TempDir dir;
  const std::string path = dir.file("model.txt");
  write_text(path, "{}");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "^read_model_file: " + re_escape(path) + ": unknown extension '\\.txt' \\(expected \\.json or \\.mat\\)"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::write_model_file(dir.file("model.csv"), small_model()); },
                                 "^write_model_file: .*model\\.csv: unknown extension '\\.csv'"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(dir.file("noext")); }, "unknown extension ''"));
}

TEST(ModelFile, ExtensionIsCaseInsensitive) {
  TempDir dir;
  const std::string path = dir.file("UPPER.JSON");
  ase::write_model_file(path, small_model());
  EXPECT_EQ(ase::read_model_file(path).sys.n(), 3);
}

TEST(ModelFile, RejectsMissingFile) {
  TempDir dir;
  for (const char* name : {"absent.json", "absent.mat"}) {
    const std::string path = dir.file(name);
    EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                   "^read_model_file: " + re_escape(path) + ": file does not exist"));
  }
}

TEST(ModelFile, RejectsWritingIntoMissingFolder) {
  TempDir dir;
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::write_model_file(dir.file("no/such/dir/m.json"), small_model()); },
                                 "^write_model_file: .*m\\.json: cannot create"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::write_model_file(dir.file("no/such/dir/m.mat"), small_model()); },
                                 "^write_model_file: .*cannot create"));
}

TEST(ModelFile, WriteValidatesTheModel) {
  TempDir dir;
  ase::StateSpace sys = small_model();
  sys.B = Eigen::MatrixXd::Ones(2, 2);
  const std::string path = dir.file("bad.json");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::write_model_file(path, sys); },
                                 "^write_model_file: " + re_escape(path) + ": B has 2 rows, A has 3"));
  EXPECT_FALSE(fs::exists(path));
}

// ---------------------------------------------------------------------------
// .mat files

TEST(MatModelFile, RoundTripsThroughWriteMatVariables) {
  TempDir dir;
  std::mt19937 gen(7u);
  const Eigen::MatrixXd A = tricky_matrix(gen, 5, 5), B = tricky_matrix(gen, 5, 2), C = tricky_matrix(gen, 3, 5);
  const Eigen::MatrixXd E = Eigen::MatrixXd::Identity(5, 5) * 2.0;
  Eigen::MatrixXd hsv(5, 1);
  hsv << 5, 4, 3, 2, 1;
  const std::string path = dir.file("plant.mat");
  ase::write_mat_variables(path, {{"A", A}, {"B", B}, {"C", C}, {"E", E}, {"hsv", hsv}, {"w", Eigen::MatrixXd::Ones(3, 1)}});
  const ase::ModelFile m = ase::read_model_file(path);
  EXPECT_TRUE(bit_identical(m.sys.A, A));
  EXPECT_TRUE(bit_identical(m.sys.B, B));
  EXPECT_TRUE(bit_identical(m.sys.C, C));
  EXPECT_EQ(m.sys.D.rows(), 3);
  EXPECT_EQ(m.sys.D.cols(), 2);
  EXPECT_TRUE(m.sys.D.isZero(0.0)) << "D omitted -> zero";
  ASSERT_TRUE(m.E.has_value());
  EXPECT_TRUE(bit_identical(*m.E, E));
  ASSERT_TRUE(m.reference_hsv.has_value());
  EXPECT_EQ(m.reference_hsv->size(), 5);
  EXPECT_EQ((*m.reference_hsv)(0), 5.0);
  EXPECT_EQ(m.sys.name, "plant");
  EXPECT_TRUE(m.sys.state_kinds.empty());
  EXPECT_EQ(m.source, path);
  EXPECT_EQ(ase::list_mat_variables(path), (std::vector<std::string>{"A", "B", "C", "E", "hsv", "w"}));
}

TEST(MatModelFile, WriteModelFileRoundTripsABCD) {
  TempDir dir;
  const ase::StateSpace sys = small_model();
  const std::string path = dir.file("small.mat");
  ase::write_model_file(path, sys);
  const ase::ModelFile m = ase::read_model_file(path);
  EXPECT_TRUE(bit_identical(m.sys.A, sys.A));
  EXPECT_TRUE(bit_identical(m.sys.B, sys.B));
  EXPECT_TRUE(bit_identical(m.sys.C, sys.C));
  EXPECT_TRUE(bit_identical(m.sys.D, sys.D));
  EXPECT_FALSE(m.E.has_value());
  EXPECT_FALSE(m.reference_hsv.has_value());
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

TEST(MatModelFile, ReadsMatlab73HdfFiles) {
  TempDir dir;
  const ase::StateSpace sys = small_model();
  const std::string path = dir.file("v73.mat");
  ase::write_mat_variables(path, {{"A", sys.A}, {"B", sys.B}, {"C", sys.C}, {"D", sys.D}}, ase::MatVersion::kV73);
  const ase::ModelFile m = ase::read_model_file(path);
  EXPECT_TRUE(bit_identical(m.sys.A, sys.A));
  EXPECT_TRUE(bit_identical(m.sys.D, sys.D));
}

TEST(MatModelFile, RejectsMissingVariableB) {
  TempDir dir;
  const std::string path = dir.file("nob.mat");
  ase::write_mat_variables(path, {{"A", -Eigen::MatrixXd::Identity(2, 2)}, {"C", Eigen::MatrixXd::Ones(1, 2)}});
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "^read_model_file: " + re_escape(path) +
                                     ": variable 'B' is missing \\(A, B and C are required; the file has A, C\\)"));
}

TEST(MatModelFile, RejectsWrongShapesNaNAndBadHsv) {
  TempDir dir;
  const Eigen::MatrixXd A = -Eigen::MatrixXd::Identity(3, 3);
  const std::string shapes = dir.file("shapes.mat");
  ase::write_mat_variables(shapes, {{"A", A}, {"B", Eigen::MatrixXd::Ones(2, 1)}, {"C", Eigen::MatrixXd::Ones(1, 3)}});
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(shapes); },
                                 "^read_model_file: " + re_escape(shapes) + ": B has 2 rows, A has 3"));

  Eigen::MatrixXd An = A;
  An(1, 0) = std::nan("");
  const std::string nan = dir.file("nan.mat");
  ase::write_mat_variables(nan, {{"A", An}, {"B", Eigen::MatrixXd::Ones(3, 1)}, {"C", Eigen::MatrixXd::Ones(1, 3)}});
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(nan); },
                                 "^read_model_file: " + re_escape(nan) + R"(: A\(1,0\) is NaN)"));

  const std::string hsv = dir.file("hsv.mat");
  ase::write_mat_variables(hsv, {{"A", A}, {"B", Eigen::MatrixXd::Ones(3, 1)}, {"C", Eigen::MatrixXd::Ones(1, 3)},
                                 {"hsv", Eigen::MatrixXd::Ones(2, 2)}});
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(hsv); }, ": variable 'hsv' is 2 x 2, expected a vector"));

  const std::string e = dir.file("e.mat");
  ase::write_mat_variables(e, {{"A", A}, {"B", Eigen::MatrixXd::Ones(3, 1)}, {"C", Eigen::MatrixXd::Ones(1, 3)},
                               {"E", Eigen::MatrixXd::Ones(3, 2)}});
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(e); }, ": variable 'E' is 3 x 2, expected 3 x 3"));
}

TEST(MatModelFile, RejectsFileThatIsNotMat) {
  TempDir dir;
  const std::string path = dir.file("text.mat");
  write_text(path, "this is not a MAT-file\n");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_model_file(path); },
                                 "^read_model_file: " + re_escape(path) + ": cannot be opened as a MATLAB \\.mat file"));
}

// Level-5 files built byte by byte (MAT-File Format, MathWorks): a 128-byte
// header and data elements, little-endian ("IM").
std::string le32(uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }
std::string mat_tag(uint32_t type, uint32_t nbytes) { return le32(type) + le32(nbytes); }
std::string mat_header() {
  std::string h = "MATLAB 5.0 MAT-file, written by io_test";
  h.resize(124, ' ');
  return h + std::string("\x00\x01", 2) + "IM";
}
/// One uncompressed miMATRIX: a 2 x 2 double 'A' unless told otherwise.
std::string mat_double(uint32_t dims_bytes = 8, uint32_t data_bytes = 32, uint32_t cls = 6) {
  std::string m = mat_tag(6, 8) + le32(cls) + le32(0);
  m += mat_tag(5, dims_bytes) + le32(2) + le32(2);
  m += le32(1u << 16 | 1) + std::string("A\0\0\0", 4);  // small element: miINT8, 1 byte
  m += mat_tag(9, data_bytes);
  for (double v : {-1.0, 0.0, 0.0, -2.0}) m += std::string(reinterpret_cast<const char*>(&v), 8);
  return mat_tag(14, static_cast<uint32_t>(m.size())) + m;
}
std::string mat_compressed(const std::string& element) {
  uLongf n = compressBound(element.size());
  std::string z(n, '\0');
  EXPECT_EQ(compress(reinterpret_cast<Bytef*>(z.data()), &n, reinterpret_cast<const Bytef*>(element.data()),
                     element.size()),
            Z_OK);
  z.resize(n);
  return mat_tag(15, static_cast<uint32_t>(n)) + z;
}

// Found by tests/fuzz/fuzz_mat_files: matio 1.5.23 allocates what a file
// declares before reading it (a 365-byte file: calloc 8 GB, 1 GB touched,
// 43 s). Each declared size is checked against the bytes that hold it first,
// and the refusal names the element; a well-formed file still reads.
TEST(MatVariables, DeclaredSizesTheFileCannotHoldAreRefusedBeforeMatioReadsThem) {
  TempDir dir;
  const auto file = [&](const std::string& name, const std::string& bytes) {
    const std::string path = dir.file(name);
    write_text(path, bytes);
    return path;
  };
  const std::string good = file("good.mat", mat_header() + mat_double());
  EXPECT_EQ(ase::read_mat_variables(good, {"A"}).at("A")(1, 1), -2.0);
  const std::string zgood = file("zgood.mat", mat_header() + mat_compressed(mat_double()));
  EXPECT_EQ(ase::read_mat_variables(zgood, {"A"}).at("A")(0, 0), -1.0);

  const auto refused = [&](const std::string& path, const std::string& why) {
    return ThrowsInvalidInput([&] { ase::read_mat_variables(path, {"A"}); },
                              "^read_mat_variables: " + re_escape(path) + ": .*" + why +
                                  ".*refused before it is read");
  };
  // Dimensions that declare 4 GiB (the fuzz finding's shape), plain and compressed.
  EXPECT_TRUE(refused(file("dims.mat", mat_header() + mat_double(0xF0000010u)),
                      R"(\(dimensions\) declares 4026531856 bytes)"));
  EXPECT_TRUE(refused(file("zdims.mat", mat_header() + mat_compressed(mat_double(0xF0000010u))),
                      R"(\(dimensions\) declares 4026531856 bytes)"));
  // Data that does not match the dimensions.
  EXPECT_TRUE(refused(file("data.mat", mat_header() + mat_double(8, 24)),
                      "variable 'A' declares 4 elements; its data holds 24 bytes"));
  // A top-level element longer than the file.
  std::string cut = mat_header() + mat_double();
  cut.resize(cut.size() - 16);
  EXPECT_TRUE(refused(file("cut.mat", cut), "data element 1 \\(at byte 128\\) declares 80 bytes; the file has 64"));
  // A variable of 0 bytes, headers after it (matio read them: 3.6 GB).
  EXPECT_TRUE(refused(file("empty.mat", mat_header() + mat_compressed(mat_tag(14, 0) + mat_double().substr(8))),
                      "a matrix element of 0 bytes"));
  // A cell whose elements are not matrices.
  EXPECT_TRUE(refused(file("cell.mat", mat_header() + mat_double(8, 32, 1)),
                      R"(variable 'A' element 1 is not a matrix element \(type 9\))"));
  // Level 4: a name of 1e9 bytes.
  std::string v4 = le32(0) + le32(2) + le32(2) + le32(0) + le32(1000000000u) + "A";
  EXPECT_TRUE(refused(file("v4.mat", v4), "matrix 1 \\(at byte 0\\) declares a name of 1000000000 bytes"));
}

TEST(MatVariables, MissingVariablesAreAbsentFromTheResult) {
  TempDir dir;
  const std::string path = dir.file("few.mat");
  ase::write_mat_variables(path, {{"x", Eigen::MatrixXd::Ones(2, 3)}, {"empty", Eigen::MatrixXd(0, 0)}});
  const auto vars = ase::read_mat_variables(path, {"x", "y", "empty"});
  EXPECT_EQ(vars.size(), 2u);
  EXPECT_EQ(vars.at("x").rows(), 2);
  EXPECT_EQ(vars.at("x").cols(), 3);
  EXPECT_EQ(vars.at("empty").size(), 0);
  EXPECT_EQ(vars.count("y"), 0u);
}

TEST(MatVariables, RejectsMissingFileAndBadNames) {
  TempDir dir;
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_mat_variables(dir.file("none.mat"), {"A"}); },
                                 "^read_mat_variables: .*none\\.mat: file does not exist"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::write_mat_variables(dir.file("n.mat"), {{"1x", Eigen::MatrixXd::Ones(1, 1)}}); },
                                 "^write_mat_variables: .*: variable name '1x' is not a MATLAB identifier"));
  EXPECT_TRUE(ThrowsInvalidInput(
      [&] { ase::write_mat_variables(dir.file("n.mat"), {{"A", Eigen::MatrixXd::Ones(1, 1)}, {"A", Eigen::MatrixXd::Ones(1, 1)}}); },
      "variable name 'A' appears twice"));
}

TEST(MatVariables, ConvertsIntegerLogicalSingleAndSparseClassesToDouble) {
  TempDir dir;
  using W = Mat5Writer;
  W w;
  // logical 2x2 [1 0; 1 1], column-major
  w.add("L", W::mxUINT8, W::kLogical, {2, 2}, {W::element(W::miUINT8, W::bytes(std::vector<std::uint8_t>{1, 1, 0, 1}))});
  // int16 2x3 [-3 0 7; 2 -32768 1]
  w.add("I16", W::mxINT16, 0, {2, 3},
        {W::element(W::miINT16, W::bytes(std::vector<std::int16_t>{-3, 2, 0, -32768, 7, 1}))});
  // single 1x2
  w.add("S", W::mxSINGLE, 0, {1, 2}, {W::element(W::miSINGLE, W::bytes(std::vector<float>{0.5f, -2.25f}))});
  // uint64 1x1
  w.add("U64", W::mxUINT64, 0, {1, 1},
        {W::element(W::miUINT64, W::bytes(std::vector<std::uint64_t>{std::uint64_t{1} << 40}))});
  // double class stored compactly as uint8 (MATLAB does this for small integers)
  w.add("Dpacked", W::mxDOUBLE, 0, {3, 1}, {W::element(W::miUINT8, W::bytes(std::vector<std::uint8_t>{0, 1, 255}))});
  // sparse 3x2: (2,0) = 5, (0,1) = -1.5
  w.add("SP", W::mxSPARSE, 0, {3, 2},
        {W::element(W::miINT32, W::bytes(std::vector<std::int32_t>{2, 0})),
         W::element(W::miINT32, W::bytes(std::vector<std::int32_t>{0, 1, 2})),
         W::element(W::miDOUBLE, W::bytes(std::vector<double>{5.0, -1.5}))},
        2);
  // sparse 4x1 whose values are stored as uint8, as heat-cont.mat's B and C; nzmax 3 > 1 live entry
  w.add("SPu8", W::mxSPARSE, 0, {4, 1},
        {W::element(W::miINT32, W::bytes(std::vector<std::int32_t>{3, 0, 0})),
         W::element(W::miINT32, W::bytes(std::vector<std::int32_t>{0, 1})),
         W::element(W::miUINT8, W::bytes(std::vector<std::uint8_t>{1}))},
        3);
  const std::string path = dir.file("classes.mat");
  w.save(path);

  const auto v = ase::read_mat_variables(path, {"L", "I16", "S", "U64", "Dpacked", "SP", "SPu8"});
  ASSERT_EQ(v.size(), 7u);
  Eigen::MatrixXd L(2, 2);
  L << 1, 0, 1, 1;
  EXPECT_EQ(v.at("L"), L);
  Eigen::MatrixXd I16(2, 3);
  I16 << -3, 0, 7, 2, -32768, 1;
  EXPECT_EQ(v.at("I16"), I16);
  EXPECT_EQ(v.at("S")(0, 1), -2.25);
  EXPECT_EQ(v.at("U64")(0, 0), 1099511627776.0);
  EXPECT_EQ(v.at("Dpacked")(2, 0), 255.0);
  Eigen::MatrixXd SP = Eigen::MatrixXd::Zero(3, 2);
  SP(2, 0) = 5;
  SP(0, 1) = -1.5;
  EXPECT_EQ(v.at("SP"), SP);
  Eigen::MatrixXd SPu8 = Eigen::MatrixXd::Zero(4, 1);
  SPu8(3, 0) = 1;
  EXPECT_EQ(v.at("SPu8"), SPu8);
}

TEST(MatVariables, RejectsComplexCharAndThreeDimensionalVariables) {
  TempDir dir;
  using W = Mat5Writer;
  W w;
  w.add("Z", W::mxDOUBLE, W::kComplex, {1, 1},
        {W::element(W::miDOUBLE, W::bytes(std::vector<double>{1.0})), W::element(W::miDOUBLE, W::bytes(std::vector<double>{2.0}))});
  w.add("T", W::mxCHAR, 0, {1, 2}, {W::element(W::miUINT16, W::bytes(std::vector<std::uint16_t>{'a', 'b'}))});
  w.add("N3", W::mxDOUBLE, 0, {2, 1, 2}, {W::element(W::miDOUBLE, W::bytes(std::vector<double>{1, 2, 3, 4}))});
  const std::string path = dir.file("bad.mat");
  w.save(path);
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_mat_variables(path, {"Z"}); },
                                 "^read_mat_variables: " + re_escape(path) +
                                     ": variable 'Z' is complex; only real matrices are supported"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_mat_variables(path, {"T"}); },
                                 "variable 'T' is a char array, not a numeric matrix"));
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_mat_variables(path, {"N3"}); },
                                 "variable 'N3' has 3 dimensions \\(2 x 1 x 2\\), expected a 2-D matrix"));
}

// ---------------------------------------------------------------------------
// NICONET benchmark models (reference data)

struct NiconetCase {
  const char* name;
  int n, m, p;
  bool has_hsv;
};

TEST(Niconet, ReadsEveryBenchmarkWithExpectedSizesAndReferenceHsv) {
  const NiconetCase cases[] = {{"building", 48, 1, 1, true}, {"CDplayer", 120, 2, 2, true},
                               {"heat-cont", 200, 1, 1, true}, {"random", 200, 1, 1, true},
                               {"iss", 270, 3, 3, true},       {"beam", 348, 1, 1, true},
                               {"ISS12A", 1412, 3, 3, false}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    ASE_REQUIRE_DATA(std::string("niconet/") + c.name + ".mat");
    const ase::ModelFile m = ase::test::load_niconet(c.name);
    EXPECT_EQ(m.sys.n(), c.n);
    EXPECT_EQ(m.sys.m(), c.m);
    EXPECT_EQ(m.sys.p(), c.p);
    EXPECT_EQ(m.sys.name, c.name);
    EXPECT_FALSE(m.E.has_value());
    EXPECT_GT(m.sys.A.cwiseAbs().maxCoeff(), 0.0);
    EXPECT_GT(m.sys.B.cwiseAbs().maxCoeff(), 0.0);
    EXPECT_GT(m.sys.C.cwiseAbs().maxCoeff(), 0.0);
    ASSERT_EQ(m.reference_hsv.has_value(), c.has_hsv);
    if (!c.has_hsv) continue;
    const Eigen::VectorXd& h = *m.reference_hsv;
    EXPECT_EQ(h.size(), c.n);
    EXPECT_TRUE(h.allFinite());
    EXPECT_GT(h.minCoeff(), 0.0);
    for (Eigen::Index k = 1; k < h.size(); ++k) {
      ASSERT_LE(h(k), h(k - 1)) << "hsv not descending at " << k;
    }
  }
}

TEST(Niconet, HeatContStoresBAndCAsSparseUint8Unit) {
  ASE_REQUIRE_DATA("niconet/heat-cont.mat");
  const ase::ModelFile m = ase::test::load_niconet("heat-cont");
  EXPECT_EQ(m.sys.B.sum(), 1.0);
  EXPECT_EQ(m.sys.B.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_EQ(m.sys.C.sum(), 1.0);
  EXPECT_TRUE(m.sys.D.isZero(0.0));
}

TEST(Niconet, Iss12aReadsStoredD) {
  ASE_REQUIRE_DATA("niconet/ISS12A.mat");
  const auto vars = ase::read_mat_variables(ase::test::data_path("niconet/ISS12A.mat"), {"D"});
  ASSERT_EQ(vars.count("D"), 1u);
  EXPECT_EQ(vars.at("D").rows(), 3);
  EXPECT_EQ(vars.at("D").cols(), 3);
}

TEST(Niconet, RandomStoresComplexMagnitudeThatIsRejected) {
  ASE_REQUIRE_DATA("niconet/random.mat");
  const std::string path = ase::test::data_path("niconet/random.mat");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::read_mat_variables(path, {"mag"}); }, "variable 'mag' is complex"));
  EXPECT_EQ(ase::read_mat_variables(path, {"w"}).at("w").cols(), 1);
}

TEST(Niconet, ReadsSparseDescriptorRail1357) {
  ASE_REQUIRE_DATA("niconet/rail_1357.mat");
  const ase::ModelFile m = ase::read_model_file(ase::test::data_path("niconet/rail_1357.mat"));
  EXPECT_EQ(m.sys.n(), 1357);
  EXPECT_EQ(m.sys.m(), 7);
  EXPECT_EQ(m.sys.p(), 6);
  ASSERT_TRUE(m.E.has_value());
  EXPECT_EQ(m.E->rows(), 1357);
  EXPECT_EQ((m.E->array() != 0.0).count(), 8997);  // nnz of the stored sparse E
}

// ---------------------------------------------------------------------------
// SLICOT example data and results (reference data)

TEST(SlicotData, ReadsAB09ADExample) {
  ASE_REQUIRE_DATA("slicot/AB09AD.dat");
  const auto ex = ase::test::read_slicot_reduction_example(ase::test::data_path("slicot/AB09AD.dat"));
  EXPECT_EQ(ex.routine, "AB09AD");
  EXPECT_EQ(ex.sys.n(), 7);
  EXPECT_EQ(ex.sys.m(), 2);
  EXPECT_EQ(ex.sys.p(), 3);
  EXPECT_EQ(ex.sys.A(0, 0), -0.04165);
  EXPECT_EQ(ex.sys.A(4, 6), 4.92);  // last entry of row 5: A is read row by row
  EXPECT_EQ(ex.sys.B(1, 0), 12.5);
  EXPECT_EQ(ex.sys.B(5, 1), 12.5);
  EXPECT_EQ(ex.sys.C(1, 3), 1.0);
  EXPECT_TRUE(ex.sys.D.isZero(0.0));
  EXPECT_FALSE(ex.has_d);
  EXPECT_EQ(ex.tol1, 0.1);
  EXPECT_FALSE(ex.alpha.has_value());
  EXPECT_FALSE(ex.tol2.has_value());
  EXPECT_EQ(ex.nr, 0);
  EXPECT_EQ(ex.dico, 'C');
  EXPECT_EQ(ex.job, 'N');
  EXPECT_EQ(ex.equil, 'N');
  EXPECT_EQ(ex.ordsel, 'A');
}

TEST(SlicotData, ReadsAlphaWithFortranDExponentFromAB09MD) {
  ASE_REQUIRE_DATA("slicot/AB09MD.dat");
  const auto ex = ase::test::read_slicot_reduction_example(ase::test::data_path("slicot/AB09MD.dat"));
  ASSERT_TRUE(ex.alpha.has_value());
  EXPECT_EQ(*ex.alpha, -0.6);
  EXPECT_EQ(ex.tol1, 0.1);
  EXPECT_FALSE(ex.has_d);
  EXPECT_EQ(ex.sys.C(2, 4), 1.0);
}

TEST(SlicotData, ReadsDAndTol2FromAB09BDAndAB09ND) {
  for (const char* name : {"AB09BD", "AB09ND"}) {
    SCOPED_TRACE(name);
    ASE_REQUIRE_DATA(std::string("slicot/") + name + ".dat");
    const auto ex = ase::test::read_slicot_reduction_example(ase::test::data_path(std::string("slicot/") + name + ".dat"));
    EXPECT_TRUE(ex.has_d);
    EXPECT_EQ(ex.sys.D.rows(), 3);
    EXPECT_EQ(ex.sys.D.cols(), 2);
    ASSERT_TRUE(ex.tol2.has_value());
    EXPECT_EQ(*ex.tol2, 1e-14);
    EXPECT_EQ(ex.tol1, 0.1);
    EXPECT_EQ(ex.alpha.has_value(), std::string(name) == "AB09ND");
  }
}

TEST(SlicotData, ReadsSB03MDAndSB03ODExamples) {
  ASE_REQUIRE_DATA("slicot/SB03MD.dat");
  ASE_REQUIRE_DATA("slicot/SB03OD.dat");
  const auto md = ase::test::read_slicot_sb03md_example(ase::test::data_path("slicot/SB03MD.dat"));
  EXPECT_EQ(md.n, 3);
  EXPECT_EQ(md.dico, 'D');
  EXPECT_EQ(md.fact, 'N');
  EXPECT_EQ(md.job, 'X');
  EXPECT_EQ(md.trana, 'N');
  EXPECT_EQ(md.A(0, 1), 1.0);
  EXPECT_EQ(md.A(1, 1), 3.0);
  EXPECT_EQ(md.C(0, 1), 24.0);
  EXPECT_EQ(md.C(2, 2), 40.0);
  EXPECT_FALSE(md.U.has_value());

  const auto od = ase::test::read_slicot_sb03od_example(ase::test::data_path("slicot/SB03OD.dat"));
  EXPECT_EQ(od.n, 4);
  EXPECT_EQ(od.m, 5);
  EXPECT_EQ(od.dico, 'C');
  EXPECT_EQ(od.trans, 'N');
  EXPECT_EQ(od.A(0, 1), 37.0);
  EXPECT_EQ(od.B.rows(), 5);  // TRANS = 'N': B is M x N
  EXPECT_EQ(od.B.cols(), 4);
  EXPECT_EQ(od.B(0, 1), 2.5);
  EXPECT_EQ(od.B(4, 3), 3.5);
}

TEST(SlicotData, ReadsAB09ADResult) {
  ASE_REQUIRE_DATA("slicot/AB09AD.res");
  const auto r = ase::test::read_slicot_reduction_result(ase::test::data_path("slicot/AB09AD.res"));
  EXPECT_EQ(r.routine, "AB09AD");
  EXPECT_EQ(r.order, 5);
  ASSERT_EQ(r.hsv.size(), 7);
  EXPECT_EQ(r.hsv(0), 2.5139);
  EXPECT_EQ(r.hsv(6), 0.0246);
  EXPECT_EQ(r.Ar.rows(), 5);
  EXPECT_EQ(r.Ar.cols(), 5);
  EXPECT_EQ(r.Ar(0, 0), 1.3451);
  EXPECT_EQ(r.Ar(4, 4), -0.0586);
  EXPECT_EQ(r.Br.rows(), 5);
  EXPECT_EQ(r.Br.cols(), 2);
  EXPECT_EQ(r.Br(1, 1), 3.1753);
  EXPECT_EQ(r.Cr.rows(), 3);
  EXPECT_EQ(r.Cr.cols(), 5);
  EXPECT_EQ(r.Cr(1, 4), 0.8651);
  EXPECT_FALSE(r.Dr.has_value());
}

TEST(SlicotData, ReadsDrAndAlphaStableHsvFromResults) {
  ASE_REQUIRE_DATA("slicot/AB09BD.res");
  ASE_REQUIRE_DATA("slicot/AB09ND.res");
  const auto bd = ase::test::read_slicot_reduction_result(ase::test::data_path("slicot/AB09BD.res"));
  ASSERT_TRUE(bd.Dr.has_value());
  EXPECT_EQ(bd.Dr->rows(), 3);
  EXPECT_EQ(bd.Dr->cols(), 2);
  EXPECT_EQ((*bd.Dr)(0, 0), 0.0498);
  EXPECT_EQ((*bd.Dr)(0, 1), -0.0007);
  const auto nd = ase::test::read_slicot_reduction_result(ase::test::data_path("slicot/AB09ND.res"));
  EXPECT_EQ(nd.order, 5);
  EXPECT_EQ(nd.hsv.size(), 5);  // of the ALPHA-stable part only
  EXPECT_EQ(nd.hsv(0), 1.9178);
  EXPECT_EQ((*nd.Dr)(2, 0), -0.0090);
}

TEST(SlicotData, ReadsSB03MDAndSB03ODResults) {
  ASE_REQUIRE_DATA("slicot/SB03MD.res");
  ASE_REQUIRE_DATA("slicot/SB03OD.res");
  const auto md = ase::test::read_slicot_lyapunov_result(ase::test::data_path("slicot/SB03MD.res"));
  ASSERT_TRUE(md.X.has_value());
  Eigen::Matrix3d X;
  X << 2, 1, 1, 1, 3, 0, 1, 0, 4;
  EXPECT_EQ(*md.X, Eigen::MatrixXd(X));
  EXPECT_EQ(md.scale, 1.0);
  EXPECT_FALSE(md.U.has_value());

  const auto od = ase::test::read_slicot_lyapunov_result(ase::test::data_path("slicot/SB03OD.res"));
  ASSERT_TRUE(od.U.has_value());
  ASSERT_TRUE(od.X.has_value());
  EXPECT_EQ(od.U->rows(), 4);
  EXPECT_EQ((*od.U)(0, 1), 3.0);  // printed as U'(1,0)
  EXPECT_EQ((*od.U)(1, 0), 0.0);  // upper triangular
  EXPECT_EQ((*od.U)(2, 3), -2.0);
  EXPECT_EQ((*od.X)(1, 1), 10.0);
  // TRANS = 'N': X = U'U, printed to 4 decimals (exact here: integer entries).
  EXPECT_LT(((od.U->transpose() * *od.U) - *od.X).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(od.scale, 1.0);
}

TEST(SlicotData, ListDirectedReaderHandlesRepeatCountsCommasQuotesAndLineBreaks) {
  TempDir dir;
  const std::string path = dir.file("AB09ND.dat");
  write_text(path,
             " AB09ND EXAMPLE PROGRAM DATA (made up)\n"
             "  2, 1, 1, 0\n"            // the parameter list continues on the next line
             "  -.5D+0 1.D-2 1.E-14 'C' N N A   trailing words are ignored\n"
             "  -1.0 2*0.0\n"            // A row by row with a repeat count across the row boundary
             " -2.0\n"
             " 1.0 2.0\n"                // B (2 x 1)
             " 3.0, 4.0\n"               // C (1 x 2)
             " 5d-1\n");                 // D (1 x 1)
  const auto ex = ase::test::read_slicot_reduction_example(path);
  EXPECT_EQ(*ex.alpha, -0.5);
  EXPECT_EQ(ex.tol1, 0.01);
  EXPECT_EQ(ex.dico, 'C');
  Eigen::Matrix2d A;
  A << -1, 0, 0, -2;
  EXPECT_EQ(ex.sys.A, Eigen::MatrixXd(A));
  EXPECT_EQ(ex.sys.B(1, 0), 2.0);
  EXPECT_EQ(ex.sys.C(0, 1), 4.0);
  EXPECT_EQ(ex.sys.D(0, 0), 0.5);
}

TEST(SlicotData, ReportsShortFilesAndBadTokens) {
  TempDir dir;
  const std::string shortf = dir.file("short.dat");
  write_text(shortf, " AB09AD EXAMPLE PROGRAM DATA\n 2 1 1 0 1.E-1 C N N A\n 1.0 2.0 3.0\n");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::test::read_slicot_reduction_example(shortf); },
                                 "^read_slicot_reduction_example: .*: the file ends after 3 of 4 values of A"));
  const std::string bad = dir.file("bad.dat");
  write_text(bad, " AB09AD EXAMPLE PROGRAM DATA\n 2 1 1 0 1.E-1 C N N A\n 1.0 x 3.0 4.0\n");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::test::read_slicot_reduction_example(bad); },
                                 R"(line 3: 'x' is not a number \(A\(0,1\)\))"));
  const std::string other = dir.file("other.dat");
  write_text(other, " TB01PD EXAMPLE PROGRAM DATA\n");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::test::read_slicot_reduction_example(other); },
                                 "the title names routine 'TB01PD'"));
}

TEST(SlicotData, ResultReaderRejectsOverflowedFieldsAndReportedErrors) {
  TempDir dir;
  const std::string ovf = dir.file("ovf.res");
  write_text(ovf, " AB09AD EXAMPLE PROGRAM RESULTS\n\n The order of reduced model =  1\n\n"
                  " The Hankel singular values HSV are\n   1.0000 ********\n");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::test::read_slicot_reduction_result(ovf); }, "overflowed F8.4 field"));
  const std::string info = dir.file("info.res");
  write_text(info, " AB09AD EXAMPLE PROGRAM RESULTS\n\n INFO on exit from AB09AD =  1\n");
  EXPECT_TRUE(ThrowsInvalidInput([&] { ase::test::read_slicot_reduction_result(info); }, "reported INFO = 1"));
}

TEST(SharedData, DataDirectoryIsNormalisedAndPathsJoin) {
  const std::string dir = ase::test::shared_data_dir();
  EXPECT_EQ(dir.find("/../"), std::string::npos) << dir;
  EXPECT_EQ(ase::test::data_path("slicot/AB09AD.dat"), dir + "/slicot/AB09AD.dat");
}

// A study's family as MATLAB indexes it: A(i, j, k) is entry (i, j) of the
// model at grid(k) (io/family_file.h), read back by matio.
TEST(FamilyFile, AMatFamilyStacksTheModelsAlongTheThirdDimensionBesideTheGrid) {
  const std::string dir = ::testing::TempDir();
  const std::string mat = dir + "/family_" + std::to_string(getpid()) + ".mat";
  nlohmann::json doc = {{"job", "study"}, {"variable", "q"}, {"grid", {1000.0, 2000.0, 3000.0}}, {"order", 2}};
  nlohmann::json A = nlohmann::json::array(), B = nlohmann::json::array(), C = nlohmann::json::array(),
                 D = nlohmann::json::array();
  for (int k = 0; k < 3; ++k) {
    A.push_back({{1.0 + k, 2.0 + k}, {3.0 + k, 4.0 + k}});
    B.push_back({{10.0 * k}, {5.0}});
    C.push_back({{7.0, -1.0 * k}});
    D.push_back({{0.5 * k}});
  }
  doc["family"] = {{"A", A}, {"B", B}, {"C", C}, {"D", D}};
  ase::write_family_file(mat, doc);
  const ase::MatArray a = ase::read_mat_array(mat, "A");
  ASSERT_EQ(a.dims, (std::vector<size_t>{2, 2, 3}));
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) EXPECT_EQ(a.re[i + 2 * (j + 2 * k)], A[k][i][j].get<double>());
  EXPECT_EQ(ase::read_mat_array(mat, "B").dims, (std::vector<size_t>{2, 1, 3}));
  EXPECT_EQ(ase::read_mat_array(mat, "C").re[0 + 1 * (1 + 2 * 2)], -2.0);  // C(1, 2, 3)
  EXPECT_EQ(ase::read_mat_array(mat, "q").re, (std::vector<double>{1000, 2000, 3000}));
  EXPECT_EQ(ase::read_mat_array(mat, "grid").dims, (std::vector<size_t>{3, 1}));
  std::filesystem::remove(mat);
  EXPECT_THROW(ase::write_family_file(dir + "/family.txt", doc), ase::InvalidInput);
  doc["family"]["A"][1] = {{1.0}};
  EXPECT_THROW(ase::write_family_file(mat, doc), ase::InvalidInput);
}

// Over a Mach axis (Mach-major points): A(:, :, j, k) is the model at
// grid(j) and mach(k), and a stack of another length is refused.
TEST(FamilyFile, AFamilyOverAMachAxisIsAFourDimensionalArray) {
  const std::string mat = ::testing::TempDir() + "/family_mach_" + std::to_string(getpid()) + ".mat";
  nlohmann::json doc = {{"job", "study"}, {"variable", "V"}, {"grid", {60.0, 80.0, 100.0}}, {"order", 1},
                        {"mach", {0.0, 0.5}}};
  nlohmann::json A = nlohmann::json::array(), B = A, C = A, D = A;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 3; ++j) {
      A.push_back({{10.0 * k + j}});
      B.push_back({{1.0}});
      C.push_back({{1.0}});
      D.push_back({{0.0}});
    }
  doc["family"] = {{"A", A}, {"B", B}, {"C", C}, {"D", D}};
  ase::write_family_file(mat, doc);
  const ase::MatArray a = ase::read_mat_array(mat, "A");
  ASSERT_EQ(a.dims, (std::vector<size_t>{1, 1, 3, 2}));
  EXPECT_EQ(a.re[2 + 3 * 1], 12.0);  // A(1, 1, 3, 2): V = 100, Mach 0.5
  EXPECT_EQ(ase::read_mat_array(mat, "mach").re, (std::vector<double>{0.0, 0.5}));
  EXPECT_EQ(ase::read_mat_array(mat, "V").re, (std::vector<double>{60, 80, 100}));
  doc["family"]["A"].erase(5);
  EXPECT_THROW(ase::write_family_file(mat, doc), ase::InvalidInput);
  std::filesystem::remove(mat);
}

}  // namespace
