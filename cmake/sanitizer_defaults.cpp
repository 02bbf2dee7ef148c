// Linked into every executable of a sanitizer build (STRATA_SANITIZE or STRATA_FUZZ), so that the
// options hold however the program is started (ctest, the CLI tests, by hand).
// teem leaks small buffers on some of its error paths (inside libteem, unreachable from Strata's
// code); they are suppressed by module: libteem, and libz, where the allocation happens when teem
// inflates (the fast unwinder stops in zlib, which has no frame pointers, so libteem's frame may
// not be on the stack).  Strata's own zlib use (the MetaImage reader) ends its stream before
// any error is thrown, so the libz suppression hides nothing of ours.
// Unwinding on malloc stays the fast (frame-pointer) one: the slow one (_Unwind_Backtrace)
// deadlocks when llvmpipe's JIT registers a shader's EH frames, because libgcc calls malloc while
// holding the lock that the unwinder then takes again (seen as a hang in a render test).
// ASan's __tls_get_addr interception is off: LeakSanitizer's guess of a dynamic TLS block's bounds
// (its glibc-2.19 header test, google/sanitizers#1322) misfires on glibc 2.36 for some memory
// layouts, and its tracer then reads a bogus range and crashes at exit ("Tracer caught signal
// 11", seen in `strata render` of a scene with files and texture layers).  Static TLS and every
// stack and heap are still scanned.
extern "C" const char* __asan_default_options() { return "intercept_tls_get_addr=0"; }
extern "C" const char* __lsan_default_suppressions() { return "leak:libteem.so\nleak:libz.so\n"; }
extern "C" const char* __ubsan_default_options() { return "print_stacktrace=1:halt_on_error=1"; }
