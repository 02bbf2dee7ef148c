#pragma once
// The parametrization volume on disk: NAME.uvw.nrrd, a gzip-compressed NRRD of 4 float components
// per voxel (kinds "vector domain domain domain", labels u v w valid, LPS space directions and
// origin of the scan), which ParaView and 3D Slicer open as a vector volume; and NAME.uvw.json, the
// sidecar with the options, the layers' w, the seam tree, the quality report and the seconds of
// each stage (written by the caller, see sidecar_path).
#include <filesystem>

#include "strata/param/parametrize.h"

namespace strata {

/// Writes atomically (temporary name, then rename).  Throws InputError(path, reason).
void write_param(const std::filesystem::path& path, const ParamVolume& p);

/// Reads u, v, w and valid back (geom, u, v, w, valid; the reports stay empty).  Also reads
/// another tool's parametrization as a 3-component float NRRD (u v w, each in [0, 1]), valid
/// where all three are finite: NaN marks the voxels outside the object.  Throws
/// InputError(path, reason) for any other file.
ParamVolume read_param(const std::filesystem::path& path);

/// NAME.uvw.nrrd -> NAME.uvw.json; any other name: its extension replaced by .json.
std::filesystem::path sidecar_path(const std::filesystem::path& volume_path);

}  // namespace strata
