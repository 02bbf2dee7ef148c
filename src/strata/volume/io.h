#pragma once
// Reading and writing volumes in the formats scanners and visualization tools use.
//
//   NRRD (.nrrd, .nhdr)        read + write   via teem (attached/detached headers,
//   raw/gzip/bzip2/ascii,
//                                             both endiannesses, slice patterns, LIST)
//   MetaImage (.mha, .mhd)     read + write   own parser (MetaIO is not packaged on its own in
//   Debian) NIfTI-1 (.nii, .nii.gz)    read           niftilib's header struct, swapping and qform
//   code
//
// World coordinates follow ITK's convention: LPS.  Files in RAS (NIfTI, NRRD
// right-anterior-superior) have their first two world axes negated on read.  Every error is an
// InputError naming the file.
#include <cstddef>
#include <filesystem>
#include <string>

#include "strata/volume/grid.h"

namespace strata {

enum class FileFormat { nrrd, metaimage, nifti, dicom };

struct ReadOptions {
  /// Refuse volumes whose voxels need more bytes than this; 0 means the memory available now
  /// (MemAvailable from /proc/meminfo).
  std::size_t max_bytes = 0;
};

struct WriteOptions {
  bool compress = true;  ///< gzip (NRRD) or zlib CompressedData (MetaImage)
};

/// Reads any supported file; the format comes from the extension, or from the first bytes.  A
/// folder, or a file of a DICOM series, reads the series as one volume.
Volume read_volume(const std::filesystem::path& path, const ReadOptions& opt = {});

/// Writes by extension (.nrrd/.nhdr, .mha/.mhd, .nii/.nii.gz) to a temporary name, then renames
/// into place.
void write_volume(const std::filesystem::path& path, const Volume& v, const WriteOptions& opt = {});
template <class T>
void write_volume(const std::filesystem::path& path, const Grid<T>& g,
                  const WriteOptions& opt = {}) {
  write_volume(path, Volume{g}, opt);
}

FileFormat detect_format(const std::filesystem::path& path);
std::string_view to_string(FileFormat f);

/// Bytes of memory available to this process now (MemAvailable), or a large number if unknown.
std::size_t available_memory_bytes();

/// Throws InputError(path, ...) if `bytes` exceed `opt.max_bytes` (or the memory available).
void check_fits_in_memory(const std::filesystem::path& path, std::size_t bytes,
                          const ReadOptions& opt);

namespace detail {
Volume read_nrrd(const std::filesystem::path& path, const ReadOptions& opt);
Volume read_metaimage(const std::filesystem::path& path, const ReadOptions& opt);
Volume read_nifti(const std::filesystem::path& path, const ReadOptions& opt);
/// A DICOM series: `path` is its folder (searched with subfolders) or one of its files.
Volume read_dicom(const std::filesystem::path& path, const ReadOptions& opt);
/// Whether the file has DICOM's preamble and "DICM" magic.
bool looks_like_dicom(const std::filesystem::path& path);
void write_nrrd(const std::filesystem::path& final_path, const std::filesystem::path& tmp,
                const Volume& v, const WriteOptions& opt);
void write_metaimage(const std::filesystem::path& final_path, const std::filesystem::path& tmp,
                     const Volume& v, const WriteOptions& opt);
void write_nifti(const std::filesystem::path& final_path, const std::filesystem::path& tmp,
                 const Volume& v, const WriteOptions& opt);
/// Swaps bytes of n elements of size `width` in place.
void swap_bytes(void* data, std::size_t n, std::size_t width);
bool host_is_big_endian();
}  // namespace detail

}  // namespace strata
