#!/usr/bin/env bash
# The sanitizer trees (clang from Debian 12; docs/development.md, "Sanitizers and fuzzing"):
#   deploy/sanitize.sh asan [--ci|--build-only] [ctest arguments...]
#       build-asan/: AddressSanitizer + UndefinedBehaviorSanitizer (and
#       libFuzzer's coverage, so the fuzz targets of tests/fuzz/ build in
#       the same tree); without --ci every test, with --ci every test but
#       the long process-level ones (label "stress": floods, restarts, kills,
#       packet captures, which the release suite runs) and a 30 s run of each fuzz
#       target (deploy/fuzz.sh).
#   deploy/sanitize.sh tsan [--ci|--build-only] [ctest arguments...]
#       build-tsan/: ThreadSanitizer, only the targets of the service and
#       concurrency tests (label "concurrency": the in-process DDS service
#       suite, budgets, the job table and journal, the fair queue, the thread
#       pool, the two-thread Gramians) and those tests.
# Any report stops the process (-fno-sanitize-recover, halt_on_error), so a
# test with a report fails. Suppressions: deploy/sanitizers/*.supp, each
# entry with its reason (third-party code only).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

kind=${1:-}
shift || true
ci=0
build_only=0
if [ "${1:-}" = "--ci" ]; then
  ci=1
  shift
elif [ "${1:-}" = "--build-only" ]; then
  build_only=1
  shift
fi

case "$kind" in
  asan)
    dir=build-asan
    options=(-DASE_SANITIZE=address,undefined -DASE_FUZZ=ON)
    ;;
  tsan)
    dir=build-tsan
    # Threads live in core (the pool), reduction (the two Gramian threads),
    # the wire, DDS, server and client code: the other layers are compiled
    # without instrumentation (CMakeLists.txt, ASE_SANITIZE_SKIP).
    options=(-DASE_SANITIZE=thread "-DASE_SANITIZE_SKIP=ase_linalg;ase_sparse;ase_aeroelastic;ase_control;ase_io;ase_jobs")
    # ASE_TSAN_LAYERS_FROM=DIR (.ci/run: the release tree it has just
    # built from the same sources): those layers are linked from DIR's
    # archives instead of compiled again (CMakeLists.txt,
    # ASE_PREBUILT_LAYERS_DIR); unset, they are compiled here.
    options+=("-DASE_PREBUILT_LAYERS_DIR=${ASE_TSAN_LAYERS_FROM:-}")
    ;;
  *)
    echo "usage: deploy/sanitize.sh asan|tsan [--ci] [ctest arguments...]" >&2
    exit 2
    ;;
esac

bash deploy/install-deps.sh
CC=clang-14 CXX=clang++-14 cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_C_FLAGS_RELEASE="-O2 -DNDEBUG" -DCMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG" \
  -DASE_BUILD_BENCHMARKS=OFF "${options[@]}" >/dev/null

ROOT=$root
source deploy/sanitizers/env.sh

if [ "$kind" = tsan ]; then
  # Only the programs of the concurrency tests.
  targets=(dds_service_test study_hub_test budgets_test job_table_test job_journal_test fair_queue_test state_space_test
           lyapunov_test)
  cmake --build "$dir" -j"$(nproc)" --target "${targets[@]}"
  if [ "$build_only" = 1 ]; then exit 0; fi
  cd "$dir"
fastdds shm clean >/dev/null 2>&1 || true  # zombie Fast DDS segments (deploy/run-tests.sh)
  ctest --output-on-failure -j"$(nproc)" --timeout 1800 -L concurrency "$@"
  exit
fi

cmake --build "$dir" -j"$(nproc)"
if [ "$build_only" = 1 ]; then exit 0; fi
cd "$dir"
fastdds shm clean >/dev/null 2>&1 || true  # zombie Fast DDS segments (deploy/run-tests.sh)
if [ "$ci" = 1 ]; then
  # Also left to the release suite (and to a run without --ci), measured
  # under ASan here: the two slowest numerical tests (223 s and 119 s; 9 s
  # and 3 s in the release tree; their code paths run in the other Rail1357
  # and NiconetAdi tests), and the longer command-line suites (cli_options
  # 83 s, plot_figures 36 s, cli_ase_models 29 s, service_processes_secure
  # 22 s, result_schema 17 s; study_processes, 55 s in the release tree, its
  # six studies over three servers numerics-bound): the sanitized asered and
  # ase-client still run in service_processes and cli_reduce_json.
  slow='Rail1357.ReducedModelErrorIsBelowTheComputedBound|NiconetAdi.BothGramiansConvergeWithTheDefaultShifts/ISS12A'
  # Also (ASan 55, 29, 20, 18 s; the same code on smaller models in the other
  # SparseWing, AgainstAb13dd and NiconetAdi tests) and rail_5177's band job
  # (8 s in the release tree; the quadrature runs on the FE wing and the
  # random models of lowrank_frequency_limited_test).
  slow="$slow|SparseWing.GolandFlutterFromPhysicalCoordinates|AgainstAb13dd.CertifiedErrorAgreesTo1e8AtTwoOrders/beam"
  slow="$slow|NiconetAdi.BothGramiansConvergeWithTheDefaultShifts/beam|NiconetAdi.BothGramiansConvergeWithTheDefaultShifts/rail_1357"
  slow="$slow|LowRankFrequencyLimited.Rail5177BandJobReportsItsInBandError"
  slow="$slow|^cli_options\$|^plot_figures\$|^cli_ase_models\$|^service_processes_secure\$|^result_schema\$|^study_processes\$"
  ctest --output-on-failure -j"$(nproc)" --timeout 1800 -LE stress -E "$slow" "$@"
  cd "$root"
  # Two fuzz targets at a time (two cores), 30 s each, from a fixed seed: the
  # gate then fails for what a change exposes, not for what one run's luck
  # finds in code nobody touched (a CI run's 30 s once found the journal's
  # time overflow, after 15 441 runs). Fuzzing to explore is deploy/fuzz.sh
  # without a seed, for minutes.
  failed=0
  for pair in "wire_samples model_files" "journal mat_files"; do
    pids=()
    for t in $pair; do
      bash deploy/fuzz.sh "$t" 30 -seed=1 &
      pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p" || failed=1; done
  done
  exit "$failed"
else
  ctest --output-on-failure -j"$(nproc)" --timeout 1800 "$@"
fi
