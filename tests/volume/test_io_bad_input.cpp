// Bad input gets a one-line error naming the file and the reason, and loses nothing.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstring>

#include "strata/util/atomic_file.h"
#include "strata/util/error.h"
#include "strata/volume/io.h"
#include "support/support.h"

using namespace strata;
using strata::test::ScratchDir;
using strata::test::write_file;

namespace {

/// Reading `p` throws an InputError whose one-line message names the file and contains `reason`.
void expect_input_error(const std::filesystem::path& p, const std::string& reason,
                        const ReadOptions& opt = {}) {
  test::expect_read_error(p, p.string(), reason, opt);
}

std::string nrrd_header(const std::string& fields) {
  return "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4 4\nendian: little\n" + fields;
}

std::string zlib_of(const std::string& s) {
  uLongf n = compressBound(static_cast<uLong>(s.size()));
  std::string out(n, '\0');
  compress2(reinterpret_cast<Bytef*>(out.data()), &n, reinterpret_cast<const Bytef*>(s.data()),
            static_cast<uLong>(s.size()), 6);
  out.resize(n);
  return out;
}

}  // namespace

TEST(BadInput, NoSuchFileDirectoryAndEmptyFile) {
  ScratchDir dir;
  expect_input_error(dir / "absent.nrrd", "no such file");
  std::filesystem::create_directory(dir / "folder.nrrd");
  expect_input_error(dir / "folder.nrrd", "is a directory");
  write_file(dir / "empty.nrrd", "");
  expect_input_error(dir / "empty.nrrd", "empty");
  write_file(dir / "mystery.bin", "hello, not a volume");
  expect_input_error(dir / "mystery.bin", "unknown file format");
  // Raw voxels with their header beside them: the error names the header to open.
  write_file(dir / "scan.raw", std::string(64, '\0'));
  expect_input_error(dir / "scan.raw", "unknown file format (expected");
  write_file(dir / "scan.nhdr",
             "NRRD0004\ntype: uint8\ndimension: 1\nsizes: 64\n"
             "encoding: raw\ndata file: scan.raw\n\n");
  expect_input_error(dir / "scan.raw", "raw voxels need their header; open " +
                                           (dir / "scan.nhdr").string() + " beside it");
}

// An output that cannot be written is refused before anything is written, naming the file the
// user gave (never the temporary), and why: a missing folder, a file where the folder should be,
// a folder where the file should be; /proc takes no new file, not even as root.  An output
// folder may be missing (it is created) but not be under a file.
TEST(BadOutput, RefusedUpFrontNamingTheFileAndTheReason) {
  ScratchDir dir;
  write_file(dir / "file", "x");
  std::filesystem::create_directory(dir / "folder.nrrd");
  const Volume v = make_volume(VoxelType::u8, Geometry{{2, 2, 2}});
  struct Case {
    std::filesystem::path path;
    std::string reason;
  } cases[] = {
      {dir / "missing/out.nrrd", "its folder " + (dir / "missing").string() + " does not exist"},
      {dir / "file/out.nrrd", "its folder " + (dir / "file").string() + " is not a folder"},
      {dir / "folder.nrrd", "is a directory"},
      {"/proc/out.nrrd", "its folder /proc takes no new file ("},
  };
  const bool proc = std::filesystem::is_directory("/proc/self");
  for (const Case& c : cases) {
    if (!proc && c.path.string().rfind("/proc", 0) == 0) continue;  // no /proc mounted here
    for (const bool up_front : {true, false}) {
      try {
        if (up_front)
          check_writable(c.path);
        else
          write_volume(c.path, v);
        ADD_FAILURE() << c.path << " was accepted";
      } catch (const InputError& e) {
        EXPECT_EQ(e.subject(), c.path.string());
        EXPECT_NE(e.reason().find(c.reason), std::string::npos) << e.what();
        EXPECT_EQ(std::string(e.what()).find(".tmp-"), std::string::npos) << e.what();
      }
    }
  }
  EXPECT_NO_THROW(check_writable(dir / "new.nrrd"));
  EXPECT_NO_THROW(check_writable_folder(dir / "a"));                   // created later, in dir
  EXPECT_NO_THROW(check_writable_folder((dir / "a").string() + "/"));  // as the README writes it
  // Not the folders above it: a mistyped path is an error, not a new tree.
  try {
    check_writable_folder(dir / "a/b/c");
    ADD_FAILURE() << "a/b/c was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(e.reason().find("a/b does not exist"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(check_writable_folder(dir / "folder.nrrd"));
  EXPECT_THROW(check_writable_folder(dir / "file"), InputError);
  EXPECT_THROW(check_writable_folder(dir / "file/sub"), InputError);
  if (proc) {
    EXPECT_THROW(check_writable_folder("/proc/strata-report"), InputError);
  }
  EXPECT_THROW(check_writable(dir / "folder.nrrd/"), InputError);  // a folder's name
  // The probes leave nothing behind: the two files made above and nothing else.
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 2u);
}

TEST(BadInput, NrrdTruncatedAndOversizedRaw) {
  ScratchDir dir;
  write_file(dir / "short.nrrd", nrrd_header("encoding: raw\n\n") + std::string(100, 'x'));
  expect_input_error(dir / "short.nrrd", "truncated");
  write_file(dir / "long.nrrd", nrrd_header("encoding: raw\n\n") + std::string(200, 'x'));
  expect_input_error(dir / "long.nrrd", "header sizes need 128");
  write_file(dir / "d.raw", std::string(100, 'x'));
  write_file(dir / "short.nhdr", nrrd_header("encoding: raw\ndata file: d.raw\n"));
  expect_input_error(dir / "short.nhdr", "truncated");
}

TEST(BadInput, NrrdSizesOverflowOrExceedMemory) {
  ScratchDir dir;
  write_file(dir / "overflow.nrrd",
             "NRRD0004\ntype: double\ndimension: 3\nsizes: 4000000000 "
             "4000000000 4000000000\nendian: little\nencoding: raw\n\nxx");
  expect_input_error(dir / "overflow.nrrd", "too large");
  write_file(dir / "big.nrrd",
             "NRRD0004\ntype: float\ndimension: 3\nsizes: 1024 1024 1024\n"
             "endian: little\nencoding: raw\n\nxx");
  expect_input_error(dir / "big.nrrd", "memory", ReadOptions{.max_bytes = 1 << 20});
}

TEST(BadInput, NrrdUnknownTypeOrEncoding) {
  ScratchDir dir;
  write_file(dir / "t.nrrd",
             "NRRD0004\ntype: quaternion\ndimension: 3\nsizes: 2 2 2\n"
             "encoding: raw\n\n12345678");
  expect_input_error(dir / "t.nrrd", "type");
  write_file(dir / "l.nrrd",
             "NRRD0004\ntype: long long\ndimension: 3\nsizes: 1 1 1\n"
             "endian: little\nencoding: raw\n\n12345678");
  expect_input_error(dir / "l.nrrd", "not supported");
  write_file(dir / "e.nrrd",
             "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
             "encoding: zip7\n\n12345678");
  expect_input_error(dir / "e.nrrd", "encoding");
}

TEST(BadInput, NrrdMissingDetachedDataFile) {
  ScratchDir dir;
  write_file(dir / "m.nhdr", nrrd_header("encoding: raw\ndata file: nothere.raw\n"));
  expect_input_error(dir / "m.nhdr", "nothere.raw");
  write_file(dir / "p.nhdr", nrrd_header("encoding: raw\ndata file: slice.%d 1 4 1\n"));
  expect_input_error(dir / "p.nhdr", "slice.1");
}

TEST(BadInput, NrrdCorruptGzip) {
  ScratchDir dir;
  write_file(dir / "g.nrrd", nrrd_header("encoding: gzip\n\n") +
                                 std::string("\x1f\x8b\x08\x00garbage-garbage-garbage", 27));
  expect_input_error(dir / "g.nrrd", "gzip data is corrupt or truncated");
}

TEST(BadInput, MetaImageErrors) {
  ScratchDir dir;
  const std::string head =
      "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_SHORT\n";
  write_file(dir / "short.mha", head + "ElementDataFile = LOCAL\n" + std::string(10, 'x'));
  expect_input_error(dir / "short.mha", "truncated");
  write_file(dir / "long.mha", head + "ElementDataFile = LOCAL\n" + std::string(300, 'x'));
  expect_input_error(dir / "long.mha", "need 128");
  write_file(dir / "type.mha",
             "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\n"
             "ElementType = MET_QUAT\nElementDataFile = LOCAL\n12345678");
  expect_input_error(dir / "type.mha", "MET_QUAT");
  write_file(dir / "missing.mhd", head + "ElementDataFile = gone.raw\n");
  expect_input_error(dir / "missing.mhd", "gone.raw");
  write_file(dir / "z.mha", head + "CompressedData = True\nElementDataFile = LOCAL\n" +
                                std::string("\x78\x9c garbage zlib stream", 21));
  expect_input_error(dir / "z.mha", "zlib");
  write_file(dir / "zshort.mha", head + "CompressedData = True\nElementDataFile = LOCAL\n" +
                                     zlib_of(std::string(40, 'a')));
  expect_input_error(dir / "zshort.mha", "truncated");
  write_file(dir / "over.mha",
             "ObjectType = Image\nNDims = 3\nDimSize = 4000000000 4000000000 "
             "4000000000\nElementType = MET_SHORT\nElementDataFile = LOCAL\nxx");
  expect_input_error(dir / "over.mha", "overflow");
  write_file(dir / "nodims.mha",
             "ObjectType = Image\nNDims = 3\nDimSize = 4 4\n"
             "ElementType = MET_SHORT\nElementDataFile = LOCAL\nxx");
  expect_input_error(dir / "nodims.mha", "DimSize");
}

TEST(BadInput, MetaImageZlibBigEndianIsRead) {
  // Not an error: a compressed, big-endian file (as MetaIO writes on such hosts) reads correctly.
  ScratchDir dir;
  std::string data;
  for (int v = 0; v < 8; ++v) data += {static_cast<char>(0x01), static_cast<char>(v)};
  write_file(dir / "be.mha",
             "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = "
             "MET_USHORT\nBinaryDataByteOrderMSB = True\nCompressedData = True\n"
             "ElementSpacing = 0.5 0.5 2\nElementDataFile = LOCAL\n" +
                 zlib_of(data));
  const Volume v = read_volume(dir / "be.mha");
  for (int n = 0; n < 8; ++n) EXPECT_EQ(v.value(static_cast<std::size_t>(n)), 256 + n);
  EXPECT_EQ(v.geom().spacing[2], 2.0);
}

TEST(BadInput, NiftiErrors) {
  ScratchDir dir;
  std::string hdr(352, '\0');
  const std::int32_t bad = 123;
  std::memcpy(hdr.data(), &bad, 4);
  std::memcpy(hdr.data() + 344, "n+1", 4);
  write_file(dir / "bad.nii", hdr);
  expect_input_error(dir / "bad.nii", "sizeof_hdr");
  write_file(dir / "tiny.nii", std::string(100, '\0'));
  expect_input_error(dir / "tiny.nii", "too short");
  // A valid header with dims 8x8x8 int16 but no voxel data.
  std::string good(352, '\0');
  const std::int32_t size = 348;
  std::memcpy(good.data(), &size, 4);
  const std::int16_t dim[8] = {3, 8, 8, 8, 1, 1, 1, 1};
  std::memcpy(good.data() + 40, dim, sizeof dim);
  const std::int16_t datatype = 4, bitpix = 16;  // DT_INT16
  std::memcpy(good.data() + 70, &datatype, 2);
  std::memcpy(good.data() + 72, &bitpix, 2);
  const float pixdim[8] = {1, 1, 1, 1, 1, 1, 1, 1};
  std::memcpy(good.data() + 76, pixdim, sizeof pixdim);
  const float vox_offset = 352;
  std::memcpy(good.data() + 108, &vox_offset, 4);
  std::memcpy(good.data() + 344, "n+1", 4);
  write_file(dir / "trunc.nii", good + std::string(100, '\0'));
  expect_input_error(dir / "trunc.nii", "truncated");
  write_file(dir / "ok.nii", good + std::string(1024, '\0'));
  EXPECT_EQ(read_volume(dir / "ok.nii").geom().dims, (Index3{8, 8, 8}));
  std::string gz = good + std::string(1024, '\0');
  gzFile f = gzopen((dir / "corrupt.nii.gz").c_str(), "wb");
  gzwrite(f, gz.data(), static_cast<unsigned>(gz.size()));
  gzclose(f);
  std::string bytes = strata::test::read_file(dir / "corrupt.nii.gz");
  bytes.resize(bytes.size() / 2);  // cut the gzip stream in the middle of the voxel data
  write_file(dir / "corrupt.nii.gz", bytes);
  expect_input_error(dir / "corrupt.nii.gz", "");
}

TEST(BadInput, WriterLeavesNothingBehindOnFailure) {
  ScratchDir dir;
  Geometry g;
  g.dims = {2, 2, 2};
  const Grid<float> grid(g, 1.0f);
  EXPECT_THROW(write_volume(dir / "no-such-folder" / "out.nrrd", grid), InputError);
  EXPECT_THROW(write_volume(dir / "out.png", grid), InputError);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}
