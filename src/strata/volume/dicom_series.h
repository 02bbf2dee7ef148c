#pragma once
// A DICOM series as one volume, from its files' header values: which files belong together, in
// which order, on which grid, in which voxel type.  No GDCM here: io_dicom.cpp scans the headers
// and decodes the pixels, this part decides whether the slices form one regular grid at all (a
// missing slice, duplicates, a localizer of another orientation each get a one-line reason), so
// it is tested and fuzzed on its own.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "strata/volume/grid.h"

namespace strata::dicom {

/// A DICOM tag as (group << 16) | element.
constexpr std::uint32_t tag(std::uint16_t group, std::uint16_t element) {
  return (static_cast<std::uint32_t>(group) << 16) | element;
}
inline constexpr std::uint32_t kSeriesUid = tag(0x0020, 0x000e),
                               kSeriesDescription = tag(0x0008, 0x103e),
                               kSeriesNumber = tag(0x0020, 0x0011), kRows = tag(0x0028, 0x0010),
                               kColumns = tag(0x0028, 0x0011), kPosition = tag(0x0020, 0x0032),
                               kOrientation = tag(0x0020, 0x0037),
                               kPixelSpacing = tag(0x0028, 0x0030),
                               kSliceThickness = tag(0x0018, 0x0050), kFrames = tag(0x0028, 0x0008),
                               kSamples = tag(0x0028, 0x0002), kBitsAllocated = tag(0x0028, 0x0100),
                               kBitsStored = tag(0x0028, 0x0101),
                               kPixelRepresentation = tag(0x0028, 0x0103),
                               kSlope = tag(0x0028, 0x1053), kIntercept = tag(0x0028, 0x1052),
                               kHighBit = tag(0x0028, 0x0102), kPaddingValue = tag(0x0028, 0x0120),
                               kPaddingLimit = tag(0x0028, 0x0121);

/// The tags plan_series reads, in a fixed order.
const std::vector<std::uint32_t>& scanned_tags();

/// The header values (DICOM strings as stored) of every file that parsed as DICOM, by file.
struct Headers {
  std::map<std::string, std::map<std::uint32_t, std::string>> files;
  /// The value, or nullptr when the file or the tag is absent.
  const char* value(const std::string& file, std::uint32_t t) const;
};

/// PixelPaddingValue (0028,0120) and PixelPaddingRangeLimit (0028,0121): the stored values
/// (sign-extended) that mark a pixel as not part of the image, e.g. outside a CT's
/// reconstruction circle. `on` false when the file has no usable PixelPaddingValue.
struct Padding {
  bool on = false;
  std::int64_t lo = 0, hi = 0;  ///< padded: lo <= stored value <= hi
  bool contains(std::int64_t stored) const { return on && stored >= lo && stored <= hi; }
};

/// The padding of a file from its header strings (nullptr when absent). Both tags are 16 bits,
/// US or SS as the pixels are; for signed pixels a value written as unsigned (65535 for -1) is
/// read back as signed. A value that is not one integer counts as absent: padding left in place
/// shows as the very low values it is, nothing is lost.
Padding padding_of(const char* value, const char* limit, bool is_signed);

/// How to read the series: the files in order and what their pixels become.
struct SeriesPlan {
  std::string subject;     ///< what errors about the whole series name
  std::string multiframe;  ///< one multi-frame file holding the whole volume (then geom unset)
  std::vector<std::string> slices;  ///< single-frame files, by position along the slice normal
  Geometry geom;
  VoxelType type = VoxelType::i16;
  std::vector<double> slopes, intercepts;  ///< the rescale of each slice
  std::vector<Padding> padding;            ///< the padding of each slice
  int bits_allocated = 16, bits_stored = 16;
  bool is_signed = false;
};

/// `path` is what the user named: a folder (`folder`; more than one series there is an error
/// listing them) or one file (`self`, as spelled in `h`: its series is read).  `looked_at`: how
/// many files were examined, for the message when none is an image.
SeriesPlan plan_series(const std::filesystem::path& path, bool folder, const std::string& self,
                       std::size_t looked_at, const Headers& h);

/// The third axis of a stack of slices at `positions` (in stack order: a series' sorted, a
/// multi-frame file's frame order) whose planes have `normal`: the unit step from one slice to
/// the next and its length.  Refused unless the slices advance one way along the normal, by
/// equal gaps (1 %), on one straight line; `names` name each slice in the messages.
struct Stack {
  Vec3 direction;
  double spacing = 0;
};
Stack regular_stack(const std::vector<Vec3>& positions, const Vec3& normal,
                    const std::vector<std::string>& names, const std::string& subject);

/// The voxel type for stored values of `bits_stored` bits under each slope and intercept: the
/// smallest integer type holding every possible value when the rescale is integral, else f32.
VoxelType output_type(const std::string& subject, int bits_stored, bool is_signed,
                      const std::vector<double>& slopes, const std::vector<double>& intercepts);

}  // namespace strata::dicom
