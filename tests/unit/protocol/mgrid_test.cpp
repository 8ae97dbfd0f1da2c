// The .mgrid file: bit-for-bit round trips, the documented byte layout, one test per fault the
// decoder names, a deterministic fuzz loop, and the file functions' failure behaviour.
#include "membrane/protocol/mgrid.hpp"

#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::protocol {
namespace {

using Bytes = std::vector<std::byte>;

// An independent bitwise CRC-32 (reflected, polynomial 0xEDB88320), to check zlib's use.
std::uint32_t referenceCrc32(const std::byte* data, std::size_t size) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) {
    crc ^= std::uint32_t(data[i]);
    for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

std::uint32_t readU32(const Bytes& bytes, std::size_t offset) {
  std::uint32_t value = 0;
  for (std::size_t i = 0; i < 4; ++i) value |= std::uint32_t(bytes.at(offset + i)) << (8 * i);
  return value;
}

void writeU32(Bytes& bytes, std::size_t offset, std::uint32_t value) {
  for (std::size_t i = 0; i < 4; ++i) bytes.at(offset + i) = std::byte((value >> (8 * i)) & 0xFFu);
}

void writeF64(Bytes& bytes, std::size_t offset, double value) {
  const auto bits = std::bit_cast<std::uint64_t>(value);
  for (std::size_t i = 0; i < 8; ++i) bytes.at(offset + i) = std::byte((bits >> (8 * i)) & 0xFFu);
}

/// Rewrites the trailing checksum so that a deliberate fault reaches the checks behind it.
void resealChecksum(Bytes& bytes) {
  ASSERT_GE(bytes.size(), kMgridChecksumBytes);
  const std::size_t at = bytes.size() - kMgridChecksumBytes;
  writeU32(bytes, at, referenceCrc32(bytes.data(), at));
}

std::string hex32(std::uint32_t value) {
  char text[16];
  std::snprintf(text, sizeof text, "0x%08x", unsigned(value));
  return text;
}

/// A surface whose seam duplicates hold their canonical node's values; values vary in every
/// bit pattern class a double has (signs, -0, subnormals, large exponents).
Mgrid sampleGrid(int level) {
  const TetraGrid grid(level);
  Mgrid mgrid;
  mgrid.level = level;
  mgrid.positions.resize(grid.gridNodeCount() * 3);
  for (std::size_t i = 0; i < grid.gridNodeCount(); ++i) {
    const GridNode q = grid.canonical(grid.node(i));
    const double t = double(q.r) * 0.731 + double(q.c) * 1.137;
    double* xyz = &mgrid.positions[3 * i];
    xyz[0] = std::sin(t) * 3.5;
    xyz[1] = std::cos(t * 0.5) / 7.0;
    xyz[2] = double(q.r - q.c) * 1e-3;
  }
  // A few special values on interior nodes (never seam duplicates).
  const auto interior = [&](int r, int c) { return &mgrid.positions[3 * grid.index({r, c})]; };
  interior(1, 1)[0] = -0.0;
  interior(1, 1)[1] = std::numeric_limits<double>::denorm_min();
  interior(1, 1)[2] = -std::numeric_limits<double>::max();
  interior(1, 2)[0] = std::numeric_limits<double>::min();
  interior(1, 2)[1] = 1e300;
  return mgrid;
}

bool sameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

/// The decoder's error for bytes that must be rejected.
std::string rejection(const Bytes& bytes) {
  const MgridDecodeResult result = decodeMgrid(bytes);
  EXPECT_FALSE(result.grid.has_value()) << "accepted a faulty file";
  EXPECT_FALSE(result.error.empty());
  return result.error;
}

// --- round trips and layout ---------------------------------------------------------------

TEST(Mgrid, RoundTripsBitForBitAtLevels1To7) {
  for (int level = 1; level <= 7; ++level) {
    SCOPED_TRACE("level " + std::to_string(level));
    const Mgrid original = sampleGrid(level);
    const Bytes bytes = encodeMgrid(original);
    ASSERT_EQ(bytes.size(), mgridFileSize(level));
    const MgridDecodeResult decoded = decodeMgrid(bytes);
    ASSERT_TRUE(decoded.grid.has_value()) << decoded.error;
    EXPECT_TRUE(decoded.error.empty());
    EXPECT_EQ(decoded.grid->level, level);
    EXPECT_TRUE(sameBits(decoded.grid->positions, original.positions));
    EXPECT_EQ(encodeMgrid(*decoded.grid), bytes);
  }
}

TEST(Mgrid, FileSizeIsHeaderNodesAndChecksum) {
  for (int level = kMinLevel; level <= kMaxLevel; ++level) {
    const TetraGrid grid(level);
    EXPECT_EQ(mgridFileSize(level), 32 + grid.gridNodeCount() * 24 + 4) << "level " << level;
  }
  EXPECT_THROW((void)mgridFileSize(0), std::invalid_argument);
  EXPECT_THROW((void)mgridFileSize(12), std::invalid_argument);
}

TEST(Mgrid, HeaderHoldsTheDocumentedLittleEndianFields) {
  const Mgrid mgrid = sampleGrid(3);
  const Bytes bytes = encodeMgrid(mgrid);
  const std::array<unsigned, 8> magic = {0x89, 'M', 'G', 'R', '\r', '\n', 0x1A, '\n'};
  for (std::size_t i = 0; i < magic.size(); ++i) EXPECT_EQ(unsigned(bytes[i]), magic[i]) << "magic byte " << i;
  EXPECT_EQ(readU32(bytes, 8), 1u);    // version
  EXPECT_EQ(readU32(bytes, 12), 3u);   // level
  EXPECT_EQ(readU32(bytes, 16), 9u);   // rows = N + 1
  EXPECT_EQ(readU32(bytes, 20), 17u);  // cols = 2N + 1
  EXPECT_EQ(readU32(bytes, 24), 3u);   // components
  EXPECT_EQ(readU32(bytes, 28), 0u);   // reserved
  // Values in row-major node order, x y z, binary64 little-endian.
  const TetraGrid grid(3);
  const std::size_t node = grid.index({2, 5});
  for (std::size_t k = 0; k < 3; ++k) {
    std::uint64_t bits = 0;
    for (std::size_t i = 0; i < 8; ++i) bits |= std::uint64_t(bytes[32 + 8 * (3 * node + k) + i]) << (8 * i);
    EXPECT_EQ(bits, std::bit_cast<std::uint64_t>(mgrid.positions[3 * node + k]));
  }
  const std::size_t at = bytes.size() - 4;
  EXPECT_EQ(readU32(bytes, at), referenceCrc32(bytes.data(), at));
}

// --- the encoder refuses what the decoder would reject ------------------------------------

TEST(Mgrid, EncoderRejectsALevelOutOfRange) {
  for (int level : {0, -1, 12}) {
    Mgrid mgrid{level, {}};
    EXPECT_THROW((void)encodeMgrid(mgrid), std::invalid_argument) << "level " << level;
  }
}

TEST(Mgrid, EncoderRejectsASizeThatDoesNotMatchTheLevel) {
  Mgrid mgrid = sampleGrid(2);
  mgrid.positions.pop_back();
  try {
    (void)encodeMgrid(mgrid);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("level-2"), std::string::npos) << error.what();
  }
  mgrid.level = 3;
  mgrid.positions.push_back(0);
  EXPECT_THROW((void)encodeMgrid(mgrid), std::invalid_argument);
}

TEST(Mgrid, EncoderRejectsNonFiniteValuesNamingTheNode) {
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()}) {
    Mgrid mgrid = sampleGrid(2);
    const TetraGrid grid(2);
    mgrid.positions[3 * grid.index({2, 3}) + 1] = bad;
    try {
      (void)encodeMgrid(mgrid);
      FAIL() << "accepted " << bad;
    } catch (const std::invalid_argument& error) {
      EXPECT_NE(std::string(error.what()).find("(2, 3)"), std::string::npos) << error.what();
    }
  }
}

TEST(Mgrid, EncoderRejectsSeamDuplicatesThatDisagree) {
  Mgrid mgrid = sampleGrid(2);
  const TetraGrid grid(2);
  const auto [duplicate, canonical] = grid.duplicates().front();
  mgrid.positions[3 * duplicate] += 1;
  EXPECT_THROW((void)encodeMgrid(mgrid), std::invalid_argument);
}

// --- one test per fault the decoder names -------------------------------------------------

TEST(MgridDecode, RejectsEmptyInput) { EXPECT_NE(rejection({}).find("truncated"), std::string::npos); }

TEST(MgridDecode, RejectsTruncationAtEveryHeaderBoundaryAndManyOtherOffsets) {
  const Bytes bytes = encodeMgrid(sampleGrid(2));
  std::vector<std::size_t> cuts = {0, 8, 12, 16, 20, 24, 28, 32, 36, 40, 48, 56};
  for (std::size_t cut = 1; cut < 48; ++cut) cuts.push_back(cut);
  for (std::size_t cut = 48; cut < bytes.size(); cut += 37) cuts.push_back(cut);
  for (std::size_t back = 1; back <= 12; ++back) cuts.push_back(bytes.size() - back);
  for (std::size_t cut : cuts) {
    SCOPED_TRACE("cut at " + std::to_string(cut));
    const std::string error = rejection(Bytes(bytes.begin(), bytes.begin() + std::ptrdiff_t(cut)));
    EXPECT_NE(error.find("truncated"), std::string::npos) << error;
  }
}

TEST(MgridDecode, RejectsAHeaderThatPromisesMoreThanTheFileHolds) {
  // A level-11 header (a 200 MB grid) on a 36-byte file: sizes are checked before any read.
  Bytes bytes = encodeMgrid(sampleGrid(1));
  writeU32(bytes, 12, 11);
  writeU32(bytes, 16, 2049);
  writeU32(bytes, 20, 4097);
  bytes.resize(36);
  const std::string error = rejection(bytes);
  EXPECT_NE(error.find("truncated"), std::string::npos) << error;
  EXPECT_NE(error.find(std::to_string(mgridFileSize(11))), std::string::npos) << error;
}

TEST(MgridDecode, RejectsTrailingBytes) {
  const Bytes valid = encodeMgrid(sampleGrid(2));
  for (std::size_t extra : {1u, 4u, 7u, 1000u}) {
    Bytes bytes = valid;
    bytes.resize(bytes.size() + extra, std::byte{0});
    const std::string error = rejection(bytes);
    EXPECT_NE(error.find("trailing"), std::string::npos) << error;
    EXPECT_NE(error.find(std::to_string(extra) + " extra"), std::string::npos) << error;
  }
}

TEST(MgridDecode, RejectsABadMagic) {
  Bytes bytes = encodeMgrid(sampleGrid(2));
  bytes[1] = std::byte{'X'};
  const std::string error = rejection(bytes);
  EXPECT_NE(error.find("bad magic"), std::string::npos) << error;
}

TEST(MgridDecode, RejectsTextModeMangling) {
  const Bytes valid = encodeMgrid(sampleGrid(2));
  // CRLF -> LF, LF -> CRLF, and a 7-bit channel clearing the high bit.
  // Built by copying pieces (g++ 12 warns falsely on erase() near the front at -O3).
  Bytes crlfToLf(valid.begin(), valid.begin() + 4);
  crlfToLf.insert(crlfToLf.end(), valid.begin() + 5, valid.end());
  Bytes lfToCrlf(valid.begin(), valid.begin() + 7);
  lfToCrlf.push_back(std::byte{'\r'});
  lfToCrlf.insert(lfToCrlf.end(), valid.begin() + 7, valid.end());
  Bytes sevenBit = valid;
  sevenBit[0] &= std::byte{0x7F};
  for (const Bytes* mangled : {&crlfToLf, &lfToCrlf, &sevenBit}) {
    const std::string error = rejection(*mangled);
    EXPECT_NE(error.find("bad magic"), std::string::npos) << error;
  }
}

TEST(MgridDecode, RejectsAnUnsupportedVersion) {
  Bytes bytes = encodeMgrid(sampleGrid(2));
  writeU32(bytes, 8, 2);
  resealChecksum(bytes);
  const std::string error = rejection(bytes);
  EXPECT_NE(error.find("unsupported version 2"), std::string::npos) << error;
}

TEST(MgridDecode, RejectsALevelOutOfRange) {
  for (std::uint32_t level : {0u, 12u, 0xFFFFFFFFu}) {
    Bytes bytes = encodeMgrid(sampleGrid(2));
    writeU32(bytes, 12, level);
    resealChecksum(bytes);
    const std::string error = rejection(bytes);
    EXPECT_NE(error.find("level " + std::to_string(level) + " out of range"), std::string::npos) << error;
  }
}

TEST(MgridDecode, RejectsAChangedLevelWhoseRowsAndColsNoLongerMatch) {
  Bytes bytes = encodeMgrid(sampleGrid(2));
  writeU32(bytes, 12, 3);
  resealChecksum(bytes);
  const std::string error = rejection(bytes);
  EXPECT_NE(error.find("do not match level 3"), std::string::npos) << error;
}

TEST(MgridDecode, RejectsRowsOrColsThatDoNotMatchTheLevel) {
  for (std::size_t field : {16u, 20u}) {
    Bytes bytes = encodeMgrid(sampleGrid(2));
    writeU32(bytes, field, readU32(bytes, field) + 1);
    resealChecksum(bytes);
    const std::string error = rejection(bytes);
    EXPECT_NE(error.find("do not match level 2"), std::string::npos) << error;
  }
}

TEST(MgridDecode, RejectsComponentsOtherThanThree) {
  for (std::uint32_t components : {0u, 1u, 4u}) {
    Bytes bytes = encodeMgrid(sampleGrid(2));
    writeU32(bytes, 24, components);
    resealChecksum(bytes);
    const std::string error = rejection(bytes);
    EXPECT_NE(error.find("components " + std::to_string(components)), std::string::npos) << error;
  }
}

TEST(MgridDecode, RejectsANonZeroReservedField) {
  Bytes bytes = encodeMgrid(sampleGrid(2));
  writeU32(bytes, 28, 0x00010000u);
  resealChecksum(bytes);
  const std::string error = rejection(bytes);
  EXPECT_NE(error.find("reserved"), std::string::npos) << error;
  EXPECT_NE(error.find("0x00010000"), std::string::npos) << error;
}

TEST(MgridDecode, RejectsAFlippedChecksumByteShowingStoredAndComputed) {
  const Bytes valid = encodeMgrid(sampleGrid(2));
  const std::size_t at = valid.size() - 4;
  for (std::size_t k = 0; k < 4; ++k) {
    Bytes bytes = valid;
    bytes[at + k] ^= std::byte{0x5A};
    const std::string error = rejection(bytes);
    EXPECT_NE(error.find("checksum mismatch"), std::string::npos) << error;
    EXPECT_NE(error.find("stored " + hex32(readU32(bytes, at))), std::string::npos) << error;
    EXPECT_NE(error.find("computed " + hex32(readU32(valid, at))), std::string::npos) << error;
  }
}

TEST(MgridDecode, RejectsAFlippedPayloadBitThroughTheChecksum) {
  const Bytes valid = encodeMgrid(sampleGrid(2));
  for (std::size_t at : {std::size_t(8), std::size_t(33), valid.size() / 2, valid.size() - 5}) {
    Bytes bytes = valid;
    bytes[at] ^= std::byte{0x01};
    const std::string error = rejection(bytes);
    // A header bit may be caught by its own check first; a payload bit only by the checksum.
    if (at >= 32) {
      EXPECT_NE(error.find("checksum mismatch"), std::string::npos) << error;
    }
  }
}

TEST(MgridDecode, RejectsANonFiniteValueNamingTheNode) {
  const TetraGrid grid(3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {nan, inf, -inf}) {
    Bytes bytes = encodeMgrid(sampleGrid(3));
    writeF64(bytes, 32 + 8 * (3 * grid.index({4, 11}) + 2), bad);
    resealChecksum(bytes);
    const std::string error = rejection(bytes);
    EXPECT_NE(error.find("non-finite"), std::string::npos) << error;
    EXPECT_NE(error.find("(4, 11)"), std::string::npos) << error;
    EXPECT_NE(error.find("z ="), std::string::npos) << error;
  }
}

TEST(MgridDecode, RejectsEverySeamDuplicateThatDisagreesNamingTheNode) {
  const TetraGrid grid(2);
  const Bytes valid = encodeMgrid(sampleGrid(2));
  for (const auto& [duplicate, canonical] : grid.duplicates()) {
    Bytes bytes = valid;
    writeF64(bytes, 32 + 8 * (3 * duplicate + 1), 42.5);
    resealChecksum(bytes);
    const GridNode p = grid.node(duplicate);
    const GridNode q = grid.node(canonical);
    const std::string error = rejection(bytes);
    EXPECT_NE(error.find("duplicated seam node (" + std::to_string(p.r) + ", " + std::to_string(p.c) + ")"),
              std::string::npos)
        << error;
    EXPECT_NE(error.find("canonical node (" + std::to_string(q.r) + ", " + std::to_string(q.c) + ")"),
              std::string::npos)
        << error;
  }
}

TEST(MgridDecode, AcceptsNegativeZeroAgainstPositiveZeroOnASeam) {
  // Duplicates compare as numbers: -0 == +0 is the same position.
  const TetraGrid grid(2);
  Mgrid mgrid = sampleGrid(2);
  const auto [duplicate, canonical] = grid.duplicates().front();
  mgrid.positions[3 * canonical] = 0.0;
  mgrid.positions[3 * duplicate] = -0.0;
  const Bytes bytes = encodeMgrid(mgrid);
  const MgridDecodeResult decoded = decodeMgrid(bytes);
  ASSERT_TRUE(decoded.grid.has_value()) << decoded.error;
  EXPECT_TRUE(std::signbit(decoded.grid->positions[3 * duplicate]));
}

// --- hostile bytes: the decoder never throws ----------------------------------------------

TEST(MgridDecode, SurvivesThousandsOfRandomMutations) {
  std::mt19937_64 random(20240611);
  const Bytes valid = encodeMgrid(sampleGrid(2));
  std::size_t accepted = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    Bytes bytes = valid;
    const int mutations = 1 + int(random() % 4);
    for (int m = 0; m < mutations; ++m) {
      const std::size_t at = bytes.empty() ? 0 : std::size_t(random() % bytes.size());
      switch (random() % 6) {
        case 0:  // flip a bit
          if (!bytes.empty()) bytes[at] ^= std::byte(1u << (random() % 8));
          break;
        case 1:  // overwrite a byte
          if (!bytes.empty()) bytes[at] = std::byte(random() & 0xFFu);
          break;
        case 2:  // truncate
          bytes.resize(at);
          break;
        case 3:  // append garbage
          for (std::size_t k = random() % 16; k > 0; --k) bytes.push_back(std::byte(random() & 0xFFu));
          break;
        case 4:  // insert or erase a byte
          if (random() % 2 == 0) bytes.insert(bytes.begin() + std::ptrdiff_t(at), std::byte(random() & 0xFFu));
          else if (!bytes.empty()) bytes.erase(bytes.begin() + std::ptrdiff_t(at));
          break;
        default:  // a random header word (sizes, level, version...)
          if (bytes.size() >= 32) writeU32(bytes, 8 + 4 * std::size_t(random() % 6), std::uint32_t(random()));
          break;
      }
    }
    // Half the time, a valid checksum, so that the checks behind it see hostile values too.
    if (trial % 2 == 0 && bytes.size() >= kMgridChecksumBytes) resealChecksum(bytes);
    MgridDecodeResult result;
    EXPECT_NO_THROW(result = decodeMgrid(bytes));
    if (result.grid) {
      ++accepted;
      // Whatever is accepted is a well-formed file: encoding it gives the same bytes.
      EXPECT_EQ(encodeMgrid(*result.grid), bytes) << "trial " << trial;
    } else {
      EXPECT_FALSE(result.error.empty()) << "trial " << trial;
    }
  }
  EXPECT_LT(accepted, 5000u);
}

// --- files ------------------------------------------------------------------------------

class MgridFile : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device entropy;
    dir_ = std::filesystem::temp_directory_path() /
           ("membrane-mgrid-test-" + std::to_string(entropy()) + "-" + std::to_string(entropy()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }
  std::size_t entriesIn(const std::filesystem::path& dir) const {
    std::size_t count = 0;
    for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++count;
    return count;
  }
  std::filesystem::path dir_;
};

TEST_F(MgridFile, WritesAndReadsBack) {
  const std::filesystem::path path = dir_ / "sphere.mgrid";
  const Mgrid original = sampleGrid(4);
  writeMgrid(path, original);
  EXPECT_EQ(std::filesystem::file_size(path), mgridFileSize(4));
  EXPECT_EQ(entriesIn(dir_), 1u) << "a temporary file was left behind";
  const Mgrid read = readMgrid(path);
  EXPECT_EQ(read.level, 4);
  EXPECT_TRUE(sameBits(read.positions, original.positions));
}

TEST_F(MgridFile, ReplacesAnExistingFile) {
  const std::filesystem::path path = dir_ / "grid.mgrid";
  writeMgrid(path, sampleGrid(3));
  writeMgrid(path, sampleGrid(2));
  EXPECT_EQ(readMgrid(path).level, 2);
  EXPECT_EQ(entriesIn(dir_), 1u);
}

TEST_F(MgridFile, ReadingAMissingFileNamesThePath) {
  const std::filesystem::path path = dir_ / "missing.mgrid";
  try {
    (void)readMgrid(path);
    FAIL() << "read a missing file";
  } catch (const std::runtime_error& error) {
    EXPECT_EQ(std::string(error.what()).rfind(path.string() + ": ", 0), 0u) << error.what();
  }
}

TEST_F(MgridFile, ReadingADirectoryFails) { EXPECT_THROW((void)readMgrid(dir_), std::runtime_error); }

TEST_F(MgridFile, ReadingACorruptFileGivesPathAndDecoderError) {
  const std::filesystem::path path = dir_ / "corrupt.mgrid";
  Bytes bytes = encodeMgrid(sampleGrid(2));
  bytes[40] ^= std::byte{0xFF};
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  }
  try {
    (void)readMgrid(path);
    FAIL() << "read a corrupt file";
  } catch (const std::runtime_error& error) {
    EXPECT_EQ(std::string(error.what()).rfind(path.string() + ": checksum mismatch", 0), 0u) << error.what();
  }
}

TEST_F(MgridFile, WritingIntoAMissingDirectoryLeavesNothing) {
  const std::filesystem::path missing = dir_ / "no-such-dir";
  const std::filesystem::path path = missing / "grid.mgrid";
  try {
    writeMgrid(path, sampleGrid(2));
    FAIL() << "wrote into a missing directory";
  } catch (const std::runtime_error& error) {
    EXPECT_EQ(std::string(error.what()).rfind(path.string() + ": ", 0), 0u) << error.what();
  }
  EXPECT_FALSE(std::filesystem::exists(missing));
  EXPECT_EQ(entriesIn(dir_), 0u);
}

TEST_F(MgridFile, AFailedRenameLeavesNoTemporaryFile) {
  // The target is a non-empty directory: the data is written, the rename over it fails.
  const std::filesystem::path path = dir_ / "occupied";
  std::filesystem::create_directories(path / "inside");
  EXPECT_THROW(writeMgrid(path, sampleGrid(2)), std::runtime_error);
  EXPECT_EQ(entriesIn(dir_), 1u) << "a temporary file was left behind";
  EXPECT_TRUE(std::filesystem::is_directory(path / "inside"));
}

TEST_F(MgridFile, AnInvalidGridWritesNothing) {
  Mgrid mgrid = sampleGrid(2);
  mgrid.positions[5] = std::nan("");
  EXPECT_THROW(writeMgrid(dir_ / "bad.mgrid", mgrid), std::invalid_argument);
  EXPECT_EQ(entriesIn(dir_), 0u);
}

}  // namespace
}  // namespace membrane::protocol
