# The sanitizer runtime options of every sanitized run (sourced by
# deploy/sanitize.sh and deploy/fuzz.sh; ROOT is the repository root).
# Every report stops the process. The one check switched off, for
# third-party code (each with its reason):
#  - new_delete_type_mismatch=0: Fast DDS 2.9.1 deletes the readers of its
#    liveliness protocol through a base pointer of another size
#    (RTPSReader::~RTPSReader from WLP::~WLP, 64 bytes allocated, 56
#    deleted) at every participant's deletion; ASan has no per-library
#    suppression for this check. Our code's deletes are still checked for
#    every other error (use after free, double free, overflow, leaks).
# Leak suppressions are in lsan.supp, race suppressions in tsan.supp,
# ASan's own (a heap over-read in Fast DDS's discovery parser) in asan.supp.
export ASAN_OPTIONS="suppressions=$ROOT/deploy/sanitizers/asan.supp:halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1:new_delete_type_mismatch=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$ROOT/deploy/sanitizers/lsan.supp:print_suppressions=0"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$ROOT/deploy/sanitizers/tsan.supp"
