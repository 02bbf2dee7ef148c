// libFuzzer target for the DICOM series assembly (dicom_series.h): the part of the DICOM reader
// that is Strata's own.  (GDCM's parsing runs in a child process, see io_dicom.cpp: forking per
// input is too slow to fuzz, and the child's coverage would be invisible anyway.)  The input is a
// folder's headers as text: the first byte's low bit says folder or file; then one line per
// file, "name|v1|v2|..." with the values of dicom::scanned_tags() in order ("-" for absent).
// plan_series must return a plan whose grid is valid, or throw strata::InputError.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "strata/util/error.h"
#include "strata/volume/dicom_series.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool folder = data[0] & 1u;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  strata::dicom::Headers h;
  std::istringstream lines(text);
  std::string line, first;
  const auto& tags = strata::dicom::scanned_tags();
  while (std::getline(lines, line)) {
    std::istringstream fields(line);
    std::string name, v;
    if (!std::getline(fields, name, '|') || name.empty()) continue;
    if (first.empty()) first = name;
    auto& values = h.files[name];
    for (std::size_t t = 0; t < tags.size() && std::getline(fields, v, '|'); ++t)
      if (v != "-") values[tags[t]] = v;
  }
  try {
    const strata::dicom::SeriesPlan p =
        strata::dicom::plan_series("dir", folder, first, h.files.size(), h);
    if (p.multiframe.empty()) {
      const strata::Geometry& g = p.geom;
      bool ok = p.slices.size() == static_cast<std::size_t>(g.dims[2]) &&
                p.slopes.size() == p.slices.size() && p.intercepts.size() == p.slices.size() &&
                p.padding.size() == p.slices.size();
      for (const strata::dicom::Padding& pad : p.padding) ok = ok && pad.lo <= pad.hi;
      for (int a = 0; a < 3; ++a)
        ok = ok && g.dims[a] >= 1 && std::isfinite(g.spacing[a]) && g.spacing[a] > 0 &&
             std::isfinite(g.origin[a]);
      for (double d : g.direction) ok = ok && std::isfinite(d);
      if (!ok) __builtin_trap();
    }
  } catch (const strata::InputError&) {
  }
  return 0;
}
