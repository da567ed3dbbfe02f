#pragma once
// Test support: where the read-only reference data lives, a guard that skips
// a test when it is absent, and readers for the SLICOT example programs'
// data (.dat) and result (.res) files and the NICONET benchmark models.
//
// SLICOT layouts follow the example programs of SLICOT-Reference
// (examples/TAB09AD.f, TAB09BD.f, TAB09MD.f, TAB09ND.f, TSB03MD.f, TSB03OD.f):
// line 1 is a title skipped with READ(NIN, FMT='()'); every further READ is
// Fortran list-directed (FMT=*), i.e. it starts on a new line, takes blank-
// or comma-separated items across as many lines as it needs, and drops the
// rest of its last line. Matrices are read row by row,
// ((A(I,J), J = 1,N), I = 1,N). Numbers may use a D exponent (-.6D0) and
// the repeat form r*c (3*0.0). Results are written with FORMAT (20(1X,F8.4)):
// one matrix row per line, continued on further lines past 20 columns.
//
// Every reader throws ase::InvalidInput "<function>: <path>: <problem>"
// (missing file, wrong routine, too few numbers, a bad token, a missing
// section). A test should call ASE_REQUIRE_DATA first.

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "io/model_file.h"
#include "core/state_space.h"

namespace ase::test {

/// The reference data folder: $ASE_SHARED_DATA_DIR when that environment
/// variable is set and non-empty, else the compile-time ASE_SHARED_DATA_DIR
/// (tests/CMakeLists.txt: <project>/../shared/data), lexically normalised.
std::string shared_data_dir();
/// shared_data_dir() + "/" + relpath.
std::string data_path(const std::string& relpath);
/// True when shared_data_dir() is an existing folder.
bool shared_data_dir_present();
/// True when path is an existing regular file.
bool data_file_present(const std::string& path);

/// Skips the calling test ("reference data absent: <path>") when the file
/// `relpath` under shared_data_dir() is missing because the whole data folder
/// is absent. When the folder exists but the file does not, the test FAILS
/// instead: /work/shared/data/SOURCES.md asks tests to skip "only when the
/// folder is absent", and a half-present data set must not pass silently.
/// Use in a TEST body or SetUp (it returns from the function).
#define ASE_REQUIRE_DATA(relpath)                                                               \
  do {                                                                                          \
    const std::string ase_required_path_ = ::ase::test::data_path(relpath);                     \
    if (!::ase::test::data_file_present(ase_required_path_)) {                                  \
      if (!::ase::test::shared_data_dir_present()) {                                            \
        GTEST_SKIP() << "reference data absent: " << ase_required_path_;                        \
      }                                                                                         \
      FAIL() << "reference data file missing although the data folder "                         \
             << ::ase::test::shared_data_dir() << " exists: " << ase_required_path_;            \
    }                                                                                           \
  } while (0)

// ---------------------------------------------------------------------------
// SLICOT example inputs (.dat)

/// Inputs of the AB09AD / AB09BD / AB09MD / AB09ND example programs. Second
/// line of the file, per routine:
///   AB09AD: N M P NR TOL DICO JOB EQUIL ORDSEL
///   AB09BD: N M P NR TOL1 TOL2 DICO JOB EQUIL ORDSEL
///   AB09MD: N M P NR ALPHA TOL DICO JOB EQUIL ORDSEL
///   AB09ND: N M P NR ALPHA TOL1 TOL2 DICO JOB EQUIL ORDSEL
/// then A (N x N), B (N x M), C (P x N) and, for AB09BD/AB09ND only, D (P x M).
struct SlicotReductionExample {
  std::string routine;  ///< "AB09AD", ... (the first word of the title line)
  std::string title;
  ase::StateSpace sys;  ///< D is the file's for AB09BD/AB09ND, zero otherwise.
  bool has_d = false;   ///< true when the file carries D (AB09BD, AB09ND)
  int nr = 0;           ///< requested order (used when ORDSEL = 'F')
  std::optional<double> alpha;  ///< stability boundary (AB09MD, AB09ND)
  double tol1 = 0;              ///< TOL of AB09AD/AB09MD, TOL1 of AB09BD/AB09ND
  std::optional<double> tol2;   ///< TOL2 (AB09BD, AB09ND)
  char dico = 'C', job = 'B', equil = 'N', ordsel = 'A';
};
/// Reads an AB09AD/BD/MD/ND example input; the routine is taken from the
/// first word of the title line.
/// @throws ase::InvalidInput "read_slicot_reduction_example: <path>: ..."
/// for an unknown routine, a short file, a bad number, or N/M/P < 1.
SlicotReductionExample read_slicot_reduction_example(const std::string& path);

/// SB03MD example input: "N DICO FACT JOB TRANA", then A (N x N), then U
/// (N x N) only when FACT = 'F', then C (N x N), all row by row. SB03MD
/// solves op(A)'X + X op(A) = scale C (DICO = 'C') or
/// op(A)'X op(A) - X = scale C (DICO = 'D').
struct SlicotSB03MDExample {
  std::string title;
  int n = 0;
  char dico = 'C', fact = 'N', job = 'X', trana = 'N';
  Eigen::MatrixXd A;
  std::optional<Eigen::MatrixXd> U;
  Eigen::MatrixXd C;
};
/// @throws ase::InvalidInput "read_slicot_sb03md_example: <path>: ...".
SlicotSB03MDExample read_slicot_sb03md_example(const std::string& path);

/// SB03OD example input: "N M DICO FACT TRANS", then A (N x N), then Q
/// (N x N) only when FACT = 'F', then B: M x N when TRANS = 'N', else N x M,
/// row by row. SB03OD finds the Cholesky factor U of X = op(U)'op(U) with
/// op(A)'X + X op(A) = -scale^2 op(B)'op(B) (DICO = 'C').
struct SlicotSB03ODExample {
  std::string title;
  int n = 0, m = 0;
  char dico = 'C', fact = 'N', trans = 'N';
  Eigen::MatrixXd A;
  std::optional<Eigen::MatrixXd> Q;
  Eigen::MatrixXd B;
};
/// @throws ase::InvalidInput "read_slicot_sb03od_example: <path>: ...".
SlicotSB03ODExample read_slicot_sb03od_example(const std::string& path);

// ---------------------------------------------------------------------------
// SLICOT example results (.res)

/// A .res file split into its parts: a heading line followed by the lines of
/// numbers under it, and "text = number" lines.
struct SlicotResultFile {
  struct Block {
    std::string heading;                    ///< trimmed, e.g. "The reduced state dynamics matrix Ar is"
    std::vector<std::vector<double>> lines;  ///< the numbers of each line under it
    std::vector<double> flat() const;        ///< all numbers in order
  };
  std::string title;  ///< first line, trimmed ("AB09AD EXAMPLE PROGRAM RESULTS")
  std::vector<Block> blocks;
  std::vector<std::pair<std::string, double>> scalars;  ///< ("The order of reduced model", 5)
  /// First block whose heading contains `part`, or nullptr.
  const Block* find_block(const std::string& part) const;
  /// First scalar whose text contains `part`.
  std::optional<double> find_scalar(const std::string& part) const;
};
/// @throws ase::InvalidInput "read_slicot_result_file: <path>: ..." when the
/// file is missing or a field is "********" (F8.4 overflow).
SlicotResultFile read_slicot_result_file(const std::string& path);

/// AB09AD/BD/MD/ND results: "The order of reduced model = NR", the Hankel
/// singular values (of the ALPHA-stable part for MD/ND), Ar (NR x NR), Br
/// (NR x M), Cr (P x NR) and, for AB09BD/AB09ND, Dr (P x M). All values have
/// 4 decimals (F8.4).
struct SlicotReductionResult {
  std::string routine;
  int order = 0;
  Eigen::VectorXd hsv;
  Eigen::MatrixXd Ar, Br, Cr;
  std::optional<Eigen::MatrixXd> Dr;
};
/// @throws ase::InvalidInput "read_slicot_reduction_result: <path>: ..." when
/// the program reported INFO != 0, a section is missing, or a matrix's count
/// of numbers does not fit its shape.
SlicotReductionResult read_slicot_reduction_result(const std::string& path);

/// SB03MD / SB03OD results. SB03MD prints "The solution matrix X is" (row by
/// row). SB03OD prints "The transpose of the Cholesky factor U is" as the
/// lower triangle of U' (line j holds U(0..j, j)), then "The solution matrix
/// X = op(U)'*op(U) is" (line j holds column j of X). Both end with
/// "Scaling factor = ..."; SB03MD adds "Estimated separation" (JOB != 'X')
/// and "Estimated forward error bound" (JOB = 'B').
struct SlicotLyapunovResult {
  std::string routine;           ///< "SB03MD" or "SB03OD"
  std::optional<Eigen::MatrixXd> X;
  std::optional<Eigen::MatrixXd> U;  ///< SB03OD: upper triangular U (the transpose of what is printed)
  double scale = 1;
  std::optional<double> sep, ferr;
};
/// @throws ase::InvalidInput "read_slicot_lyapunov_result: <path>: ..." when
/// INFO != 0 was reported, the scale factor is missing, or a matrix block is
/// not square / triangular.
SlicotLyapunovResult read_slicot_lyapunov_result(const std::string& path);

// ---------------------------------------------------------------------------
// Riccati equations: SLICOT SB02MD / SB02OD examples and CAREX data files

/// SB02MD example input (examples/TSB02MD.f): "N DICO HINV UPLO SCAL SORT",
/// then A (N x N), Q (N x N), G (N x N), row by row. SB02MD solves
/// Q + A'X + X A - X G X = 0 (DICO = 'C').
struct SlicotSB02MDExample {
  std::string title;
  int n = 0;
  char dico = 'C', hinv = 'D', uplo = 'U', scal = 'N', sort = 'S';
  Eigen::MatrixXd A, Q, G;
};
/// @throws ase::InvalidInput "read_slicot_sb02md_example: <path>: ...".
SlicotSB02MDExample read_slicot_sb02md_example(const std::string& path);

/// SB02OD example input (examples/TSB02OD.f): "N M P TOL DICO JOBB FACT UPLO
/// JOBL SORT", then A (N x N), B (N x M; only JOBB = 'B' is supported), then
/// Q (N x N) when FACT = 'N' or 'D', else C (P x N) with Q = C'C; then
/// R (M x M) when FACT = 'N' or 'C', else D (P x M) with R = D'D; then
/// L (N x M) when JOBL = 'N'. All row by row. SB02OD solves
/// A'X + X A - (X B + L) R^-1 (B'X + L') + Q = 0 (DICO = 'C').
struct SlicotSB02ODExample {
  std::string title;
  int n = 0, m = 0, p = 0;
  double tol = 0;
  char dico = 'C', jobb = 'B', fact = 'N', uplo = 'U', jobl = 'Z', sort = 'S';
  Eigen::MatrixXd A, B;
  Eigen::MatrixXd Q, R;                 ///< as given, or formed from C / D
  std::optional<Eigen::MatrixXd> C, D;  ///< the factors when FACT says so
  std::optional<Eigen::MatrixXd> L;     ///< the cross term (JOBL = 'N')
};
/// @throws ase::InvalidInput "read_slicot_sb02od_example: <path>: ..." also for
/// JOBB = 'G' (not supported).
SlicotSB02ODExample read_slicot_sb02od_example(const std::string& path);

/// SB02MD / SB02OD results: "The solution matrix X is" (row by row, F8.4)
/// and, for SB02MD, "RCOND = ...".
struct SlicotRiccatiResult {
  std::string routine;
  Eigen::MatrixXd X;
  std::optional<double> rcond;
};
/// @throws ase::InvalidInput "read_slicot_riccati_result: <path>: ...".
SlicotRiccatiResult read_slicot_riccati_result(const std::string& path);

/// A CAREX example read from its data file slicot/benchmark_data/BB01<k>.dat
/// [Abels & Benner, CAREX, SLICOT Working Note 1999-14; SLICOT BB01AD]. The
/// files have no title; BB01AD reads them row by row (one READ per row):
///   1.3 BB01103.dat (Beale/Shafai 1989, L-1011):   n = 4, m = 2: A, B, Q0 (n x n)
///   1.4 BB01104.dat (binary distillation column): n = 8, m = 2: A, B, Q0 (n x n)
///   1.5 BB01105.dat (tubular ammonia reactor):    n = 9, m = 3: A, B
///   1.6 BB01106.dat (J-100 jet engine):            n = 30, m = 3, p = 5: A, B, C (p x n)
/// and forms G = B R^-1 B' with R = I (BB01AD IDENT(4) = '1' for all four),
/// Q = Q0 (C = I) for 1.3, 1.4, Q = I for 1.5 (C = Q0 = I), Q = C'C for 1.6
/// (Q0 = I). None of the four has a known exact solution.
struct CarexExample {
  std::string name;  ///< "CAREX 1.3 (Beale/Shafai 1989: L-1011 aircraft)", ...
  Eigen::MatrixXd A, B, G, Q;
  std::optional<Eigen::MatrixXd> C;
};
/// `example` is 3, 4, 5 or 6 (CAREX 1.k). Reads
/// shared_data_dir()/slicot/benchmark_data/BB0110<k>.dat.
/// @throws ase::InvalidInput "read_carex_example: <path>: ..." for another k,
/// a short file or a bad number.
CarexExample read_carex_example(int example);

// ---------------------------------------------------------------------------
// NICONET models

/// read_model_file(shared_data_dir()/niconet/<name>.mat), e.g. "CDplayer",
/// "heat-cont", "ISS12A". Throws what read_model_file throws.
ase::ModelFile load_niconet(const std::string& name);

}  // namespace ase::test
