// Linked into every executable of a sanitizer build (STRATA_SANITIZE or STRATA_FUZZ), so that the
// options hold however the program is started (ctest, the CLI tests, by hand).
// teem leaks small buffers on some of its error paths (inside libteem, unreachable from Strata's
// code); they are suppressed by module.  Full unwinding makes the libteem frame visible even when
// the allocation happens in zlib under teem.  Strata's own allocations are still checked.
extern "C" const char* __lsan_default_suppressions() { return "leak:libteem.so\n"; }
extern "C" const char* __asan_default_options() { return "fast_unwind_on_malloc=0"; }
extern "C" const char* __ubsan_default_options() { return "print_stacktrace=1:halt_on_error=1"; }
