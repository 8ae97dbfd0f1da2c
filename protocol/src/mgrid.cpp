#include "membrane/protocol/mgrid.hpp"

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::protocol {
namespace {

constexpr std::size_t kValueBytes = 8;

bool levelInRange(std::uint64_t level) {
  return level >= std::uint64_t(kMinLevel) && level <= std::uint64_t(kMaxLevel);
}

std::size_t payloadBytes(const TetraGrid& grid) { return grid.gridNodeCount() * kMgridComponents * kValueBytes; }

void putU32(std::vector<std::byte>& out, std::uint32_t value) {
  for (int shift = 0; shift < 32; shift += 8) out.push_back(std::byte((value >> shift) & 0xFFu));
}

void putF64(std::vector<std::byte>& out, double value) {
  const auto bits = std::bit_cast<std::uint64_t>(value);
  for (int shift = 0; shift < 64; shift += 8) out.push_back(std::byte((bits >> shift) & 0xFFu));
}

// IMPORTANT: callers check that offset + 4 (or + 8) lies inside bytes.
std::uint32_t getU32(std::span<const std::byte> bytes, std::size_t offset) {
  std::uint32_t value = 0;
  for (std::size_t i = 0; i < 4; ++i) value |= std::uint32_t(bytes[offset + i]) << (8 * i);
  return value;
}

double getF64(std::span<const std::byte> bytes, std::size_t offset) {
  std::uint64_t bits = 0;
  for (std::size_t i = 0; i < 8; ++i) bits |= std::uint64_t(bytes[offset + i]) << (8 * i);
  return std::bit_cast<double>(bits);
}

std::uint32_t crc32Of(std::span<const std::byte> bytes) {
  uLong crc = crc32_z(0L, Z_NULL, 0);
  crc = crc32_z(crc, reinterpret_cast<const Bytef*>(bytes.data()), bytes.size());
  return std::uint32_t(crc);
}

std::string hex32(std::uint32_t value) {
  char text[16];
  std::snprintf(text, sizeof text, "0x%08x", unsigned(value));
  return text;
}

std::string hexBytes(std::span<const std::byte> bytes) {
  std::string text;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    char byteText[4];
    std::snprintf(byteText, sizeof byteText, "%02x", unsigned(bytes[i]));
    if (i != 0) text += ' ';
    text += byteText;
  }
  return text;
}

std::string formatDouble(double value) {
  std::ostringstream text;
  text.precision(17);
  text << value;
  return text.str();
}

// Appending rather than "(" + ...: g++ 12 warns falsely (-Wrestrict) on a short literal plus a temporary.
std::string formatNode(GridNode p) {
  std::string text = "(";
  text += std::to_string(p.r);
  text += ", ";
  text += std::to_string(p.c);
  text += ")";
  return text;
}

std::string formatPoint(const double* xyz) {
  std::string text = "(";
  text += formatDouble(xyz[0]);
  text += ", ";
  text += formatDouble(xyz[1]);
  text += ", ";
  text += formatDouble(xyz[2]);
  text += ")";
  return text;
}

constexpr std::array<char, 3> kAxis = {'x', 'y', 'z'};

/// The first seam duplicate that differs from its canonical node, as an error; empty if none.
std::string seamMismatch(const TetraGrid& grid, const double* positions) {
  for (const auto& [duplicate, canonical] : grid.duplicates()) {
    const double* a = positions + kMgridComponents * duplicate;
    const double* b = positions + kMgridComponents * canonical;
    if (a[0] != b[0] || a[1] != b[1] || a[2] != b[2]) {
      return "duplicated seam node " + formatNode(grid.node(duplicate)) + " = " + formatPoint(a) +
             " differs from its canonical node " + formatNode(grid.node(canonical)) + " = " + formatPoint(b);
    }
  }
  return {};
}

MgridDecodeResult failure(std::string error) { return {std::nullopt, std::move(error)}; }

MgridDecodeResult decode(std::span<const std::byte> bytes) {
  const std::size_t size = bytes.size();
  if (size < kMgridMagic.size()) {
    return failure("truncated: " + std::to_string(size) + " bytes, too short for the " +
                   std::to_string(kMgridMagic.size()) + "-byte magic");
  }
  if (!std::equal(kMgridMagic.begin(), kMgridMagic.end(), bytes.begin())) {
    return failure("bad magic: not an .mgrid file, or mangled by a text-mode transfer (first bytes " +
                   hexBytes(bytes.first(kMgridMagic.size())) + ", expected " + hexBytes(kMgridMagic) + ")");
  }
  if (size < kMgridHeaderBytes) {
    return failure("truncated header: " + std::to_string(size) + " bytes, the header needs " +
                   std::to_string(kMgridHeaderBytes));
  }
  const std::uint32_t version = getU32(bytes, 8);
  const std::uint32_t level = getU32(bytes, 12);
  const std::uint32_t rows = getU32(bytes, 16);
  const std::uint32_t cols = getU32(bytes, 20);
  const std::uint32_t components = getU32(bytes, 24);
  const std::uint32_t reserved = getU32(bytes, 28);
  if (version != kMgridVersion) {
    return failure("unsupported version " + std::to_string(version) + " (this reader knows version " +
                   std::to_string(kMgridVersion) + ")");
  }
  if (!levelInRange(level)) {
    return failure("level " + std::to_string(level) + " out of range " + std::to_string(kMinLevel) + ".." +
                   std::to_string(kMaxLevel));
  }
  const TetraGrid grid(static_cast<int>(level));
  if (rows != std::uint32_t(grid.rows()) || cols != std::uint32_t(grid.cols())) {
    return failure("rows x cols " + std::to_string(rows) + " x " + std::to_string(cols) + " do not match level " +
                   std::to_string(level) + " (expected " + std::to_string(grid.rows()) + " x " +
                   std::to_string(grid.cols()) + ")");
  }
  if (components != kMgridComponents) {
    return failure("components " + std::to_string(components) + ", expected " + std::to_string(kMgridComponents) +
                   " (x, y, z)");
  }
  if (reserved != 0) return failure("reserved field is " + hex32(reserved) + ", expected 0");

  const std::size_t expected = kMgridHeaderBytes + payloadBytes(grid) + kMgridChecksumBytes;
  if (size < expected) {
    return failure("truncated: " + std::to_string(size) + " bytes, a level-" + std::to_string(level) +
                   " file is " + std::to_string(expected) + " bytes");
  }
  if (size > expected) {
    return failure("trailing bytes: " + std::to_string(size) + " bytes, a level-" + std::to_string(level) +
                   " file is exactly " + std::to_string(expected) + " (" + std::to_string(size - expected) +
                   " extra)");
  }
  const std::size_t checksumOffset = expected - kMgridChecksumBytes;
  const std::uint32_t stored = getU32(bytes, checksumOffset);
  const std::uint32_t computed = crc32Of(bytes.first(checksumOffset));
  if (stored != computed) {
    return failure("checksum mismatch: stored " + hex32(stored) + ", computed " + hex32(computed));
  }

  Mgrid result;
  result.level = int(level);
  result.positions.resize(grid.gridNodeCount() * kMgridComponents);
  for (std::size_t i = 0; i < result.positions.size(); ++i) {
    const double value = getF64(bytes, kMgridHeaderBytes + kValueBytes * i);
    if (!std::isfinite(value)) {
      return failure("non-finite value at node " + formatNode(grid.node(i / kMgridComponents)) + ": " +
                     kAxis[i % kMgridComponents] + " = " + formatDouble(value));
    }
    result.positions[i] = value;
  }
  if (std::string mismatch = seamMismatch(grid, result.positions.data()); !mismatch.empty()) {
    return failure(std::move(mismatch));
  }
  return {std::move(result), {}};
}

}  // namespace

std::size_t mgridFileSize(int level) {
  if (level < kMinLevel || level > kMaxLevel) {
    throw std::invalid_argument("mgridFileSize: level " + std::to_string(level) + " out of range " +
                                std::to_string(kMinLevel) + ".." + std::to_string(kMaxLevel));
  }
  return kMgridHeaderBytes + payloadBytes(TetraGrid(level)) + kMgridChecksumBytes;
}

std::vector<std::byte> encodeMgrid(const Mgrid& mgrid) {
  if (mgrid.level < kMinLevel || mgrid.level > kMaxLevel) {
    throw std::invalid_argument("encodeMgrid: level " + std::to_string(mgrid.level) + " out of range " +
                                std::to_string(kMinLevel) + ".." + std::to_string(kMaxLevel));
  }
  const TetraGrid grid(mgrid.level);
  const std::size_t values = grid.gridNodeCount() * kMgridComponents;
  if (mgrid.positions.size() != values) {
    throw std::invalid_argument("encodeMgrid: " + std::to_string(mgrid.positions.size()) +
                                " values, a level-" + std::to_string(mgrid.level) + " grid needs " +
                                std::to_string(values) + " (3 per node of " + std::to_string(grid.rows()) +
                                " x " + std::to_string(grid.cols()) + ")");
  }
  for (std::size_t i = 0; i < values; ++i) {
    if (!std::isfinite(mgrid.positions[i])) {
      throw std::invalid_argument("encodeMgrid: non-finite value at node " +
                                  formatNode(grid.node(i / kMgridComponents)) + ": " + kAxis[i % kMgridComponents] +
                                  " = " + formatDouble(mgrid.positions[i]));
    }
  }
  if (std::string mismatch = seamMismatch(grid, mgrid.positions.data()); !mismatch.empty()) {
    throw std::invalid_argument("encodeMgrid: " + mismatch);
  }

  std::vector<std::byte> out;
  out.reserve(kMgridHeaderBytes + values * kValueBytes + kMgridChecksumBytes);
  out.insert(out.end(), kMgridMagic.begin(), kMgridMagic.end());
  putU32(out, kMgridVersion);
  putU32(out, std::uint32_t(mgrid.level));
  putU32(out, std::uint32_t(grid.rows()));
  putU32(out, std::uint32_t(grid.cols()));
  putU32(out, kMgridComponents);
  putU32(out, 0);
  for (double value : mgrid.positions) putF64(out, value);
  putU32(out, crc32Of(out));
  return out;
}

MgridDecodeResult decodeMgrid(std::span<const std::byte> bytes) noexcept {
  try {
    return decode(bytes);
  } catch (const std::bad_alloc&) {
    return {std::nullopt, "out of memory while decoding " + std::to_string(bytes.size()) + " bytes"};
  } catch (...) {
    // Nothing above throws on bad input; this only keeps the promise of noexcept.
    return {std::nullopt, "internal error while decoding"};
  }
}

void writeMgrid(const std::filesystem::path& path, const Mgrid& grid) {
  const std::vector<std::byte> bytes = encodeMgrid(grid);

  // A name no other writer picks, beside the target so that the rename stays on one file system.
  std::random_device entropy;
  char suffix[32];
  std::snprintf(suffix, sizeof suffix, ".tmp-%08x%08x", unsigned(entropy()), unsigned(entropy()));
  std::filesystem::path temporary = path;
  temporary += suffix;

  const auto fail = [&](const std::string& what) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw std::runtime_error(path.string() + ": " + what);
  };
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) fail("cannot create " + temporary.string());
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    out.flush();
    if (!out) fail("write to " + temporary.string() + " failed");
    out.close();
    if (!out) fail("closing " + temporary.string() + " failed");
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) fail("cannot rename " + temporary.string() + " over it: " + ec.message());
}

Mgrid readMgrid(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw std::runtime_error(path.string() + ": is a directory");
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error(path.string() + ": cannot open for reading");
  const std::streamoff end = in.tellg();
  if (end < 0) throw std::runtime_error(path.string() + ": cannot tell its size");
  const auto size = std::uint64_t(end);
  // A hostile or wrong file may be huge: never read more than the largest valid .mgrid.
  if (size > mgridFileSize(kMaxLevel)) {
    throw std::runtime_error(path.string() + ": " + std::to_string(size) +
                             " bytes, larger than any .mgrid file (level " + std::to_string(kMaxLevel) + " is " +
                             std::to_string(mgridFileSize(kMaxLevel)) + ")");
  }
  std::vector<std::byte> bytes(static_cast<std::size_t>(size));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size()));
  if (!in) throw std::runtime_error(path.string() + ": read failed");
  MgridDecodeResult decoded = decodeMgrid(bytes);
  if (!decoded) throw std::runtime_error(path.string() + ": " + decoded.error);
  return std::move(*decoded.grid);
}

}  // namespace membrane::protocol
