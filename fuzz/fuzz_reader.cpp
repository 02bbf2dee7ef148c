// libFuzzer target for one reader: the input bytes become a file with the reader's extension, and
// read_volume must either return a volume or throw strata::InputError, never crash or leak.
// STRATA_FUZZ_EXT selects the reader (".nrrd", ".mha", ".nii" or ".nii.gz"; DICOM has its own
// target, fuzz_dicom_series.cpp).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "strata/util/error.h"
#include "strata/volume/io.h"

namespace {

const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("strata-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = scratch() / (std::string("input") + STRATA_FUZZ_EXT);
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  } else {
    return 0;
  }
  try {
    // Small limit so that a header claiming gigabytes is refused rather than allocated.
    const strata::Volume v = strata::read_volume(path, {.max_bytes = 16u << 20});
    volatile double sink = v.size() ? v.value(v.size() - 1) : 0.0;
    (void)sink;
  } catch (const strata::InputError&) {
  }
  return 0;
}
