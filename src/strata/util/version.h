#pragma once
// The library's version (CMake's project version), for --version and the reports' provenance.

namespace strata {

/// "0.1.0"
const char* version();

}  // namespace strata
