// Leica PTX reading and writing (see ptx.h for the format).
//
// The reader is a pipeline of three small pieces: LineSource hands out whole lines from a
// fixed-size chunk buffer (a line split by a chunk boundary is moved to the buffer's front and
// completed by the next read), splitTokens cuts a line at blanks, and parseNumber is
// std::from_chars with PTX's optional leading '+'. Nothing depends on the locale, and no
// allocation depends on a count the file claims: columns and grids grow with the points
// actually read, so a lying header cannot make the reader reserve gigabytes.
#include "meshfuse/io/ptx.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string_view>

#include "meshfuse/io/atomic_file.h"

namespace meshfuse {
namespace {

constexpr size_t kMaxLineBytes = 64 * 1024;
constexpr uint64_t kMaxPoints = std::numeric_limits<uint32_t>::max();  // source_index is 32-bit
constexpr int kHeaderLines = 10;

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

bool isBlankLine(std::string_view line) {
  for (char c : line)
    if (!isBlank(c)) return false;
  return true;
}

// Splits at blanks; returns the number of tokens, of which the first `max` are stored.
int splitTokens(std::string_view line, std::string_view* out, int max) {
  const char* p = line.data();
  const char* const end = p + line.size();
  int n = 0;
  while (true) {
    while (p != end && isBlank(*p)) ++p;
    if (p == end) return n;
    const char* b = p;
    while (p != end && !isBlank(*p)) ++p;
    if (n < max) out[n] = std::string_view(b, static_cast<size_t>(p - b));
    ++n;
  }
}

enum class NumberParse { kOk, kBad, kOutOfRange };

// std::from_chars over the whole token, also accepting one leading '+' (from_chars does not).
template <typename T>
NumberParse parseNumber(std::string_view token, T& value) {
  const char* p = token.data();
  const char* const end = p + token.size();
  if (p != end && *p == '+') {
    ++p;
    if (p == end || *p == '+' || *p == '-') return NumberParse::kBad;
  }
  const auto [q, ec] = std::from_chars(p, end, value);
  if (ec == std::errc::result_out_of_range && q == end) return NumberParse::kOutOfRange;
  return ec == std::errc() && q == end ? NumberParse::kOk : NumberParse::kBad;
}

std::string quoted(std::string_view token) {
  constexpr size_t kShown = 40;
  std::string s = "'";
  s += token.substr(0, kShown);
  if (token.size() > kShown) s += "...";
  return s + "'";
}

std::string scanName(uint32_t index) { return "scan #" + std::to_string(index); }

// Row-vector convention: world = [x y z 1] * M. The reader's one formula; the writer runs it
// too, to pick local coordinates that come back as close as possible.
Vec3 toWorld(const double (&m)[4][4], const Vec3& l) {
  return {l.x * m[0][0] + l.y * m[1][0] + l.z * m[2][0] + m[3][0],
          l.x * m[0][1] + l.y * m[1][1] + l.z * m[2][1] + m[3][1],
          l.x * m[0][2] + l.y * m[1][2] + l.z * m[2][2] + m[3][2]};
}

// The file as a sequence of lines, read `chunk` bytes at a time. The buffer holds at most one
// chunk plus one unfinished line.
class LineSource {
 public:
  LineSource() = default;
  LineSource(const LineSource&) = delete;
  LineSource& operator=(const LineSource&) = delete;
  ~LineSource() {
    if (file_) std::fclose(file_);
  }

  Status open(const std::string& path, size_t chunk) {
    path_ = path;
    chunk_ = std::clamp<size_t>(chunk, 1, size_t(1) << 30);
    file_ = std::fopen(path.c_str(), "rb");
    if (!file_) {
      const int err = errno;
      const std::string msg = path + ": cannot open: " + std::strerror(err);
      return err == ENOENT ? Status::notFound(msg) : Status::ioError(msg);
    }
    std::setvbuf(file_, nullptr, _IONBF, 0);  // our buffer is the only one
    // Allocated once: a line carried over is at most kMaxLineBytes, then one chunk.
    buf_ = std::make_unique_for_overwrite<char[]>(kMaxLineBytes + chunk_);
    return Status::ok();
  }

  // The next line, without its '\n', stays valid until the next peek() or consume(); `have` is
  // false at the end of the file. A last line without '\n' counts as a line.
  Status peek(std::string_view& line, bool& have) {
    while (!peeked_) {
      const size_t pending = end_ - begin_;
      const void* nl = scanned_ < pending
                           ? std::memchr(buf_.get() + begin_ + scanned_, '\n', pending - scanned_)
                           : nullptr;
      if (nl) {
        line_end_ = static_cast<size_t>(static_cast<const char*>(nl) - buf_.get());
        next_begin_ = line_end_ + 1;
        peeked_ = true;
      } else if (eof_) {
        if (pending == 0) {
          have = false;
          return Status::ok();
        }
        line_end_ = next_begin_ = end_;
        peeked_ = true;
      } else {
        scanned_ = pending;
        if (pending > kMaxLineBytes)
          return Status::invalid(path_ + ": line " + std::to_string(line_ + 1) +
                                 ": line longer than " + std::to_string(kMaxLineBytes) +
                                 " bytes (not PTX text)");
        MESHFUSE_RETURN_IF_ERROR(fill());
      }
    }
    line = std::string_view(buf_.get() + begin_, line_end_ - begin_);
    have = true;
    return Status::ok();
  }

  void consume() {
    assert(peeked_);
    bytes_ += next_begin_ - begin_;
    begin_ = next_begin_;
    peeked_ = false;
    scanned_ = 0;
    ++line_;
  }

  uint64_t linesConsumed() const { return line_; }
  uint64_t bytesConsumed() const { return bytes_; }

 private:
  Status fill() {
    const size_t keep = end_ - begin_;
    if (begin_ > 0) {
      std::memmove(buf_.get(), buf_.get() + begin_, keep);
      begin_ = 0;
      end_ = keep;
    }
    const size_t n = std::fread(buf_.get() + end_, 1, chunk_, file_);
    end_ += n;
    if (n < chunk_) {
      if (std::ferror(file_))
        return Status::ioError(path_ + ": read failed after line " + std::to_string(line_) + ": " +
                               std::strerror(errno));
      eof_ = true;
    }
    return Status::ok();
  }

  std::string path_;
  FILE* file_ = nullptr;
  size_t chunk_ = 1;
  std::unique_ptr<char[]> buf_;
  size_t begin_ = 0, end_ = 0;  // unconsumed bytes
  size_t scanned_ = 0;          // bytes after begin_ known to hold no '\n'
  bool peeked_ = false;
  size_t line_end_ = 0, next_begin_ = 0;
  bool eof_ = false;
  uint64_t line_ = 0;  // lines consumed
  uint64_t bytes_ = 0;
};

class PtxFileReader final : public PtxReader {
 public:
  Status open(const std::string& path, const PtxReadOptions& options) {
    path_ = path;
    return src_.open(path, options.chunk_bytes);
  }

  Result<bool> nextScan(PtxScanHeader& header) override {
    if (!failed_.isOk()) return failed_;
    if (in_scan_) {
      while (true) {
        Result<bool> more = nextColumn(skipped_);
        if (!more.isOk()) return more.status();
        if (!*more) break;
      }
    }
    std::string_view line;
    bool have = false;
    while (true) {
      MESHFUSE_RETURN_IF_ERROR(remember(src_.peek(line, have)));
      if (!have || !isBlankLine(line)) break;
      src_.consume();
    }
    if (!have) {
      if (scans_ == 0)
        return fail(src_.linesConsumed() + 1, "no scan in the file (empty, or only blank lines)");
      return false;
    }
    MESHFUSE_RETURN_IF_ERROR(readHeader());
    // The first point line decides whether the scan has colour (a missing or malformed one is
    // reported by nextColumn).
    MESHFUSE_RETURN_IF_ERROR(remember(src_.peek(line, have)));
    std::string_view tokens[8];
    header_.has_rgb = have && splitTokens(line, tokens, 8) == 7;
    values_per_point_ = 0;
    columns_done_ = 0;
    in_scan_ = true;
    ++scans_;
    header = header_;
    return true;
  }

  Result<bool> nextColumn(std::vector<PtxPoint>& column) override {
    if (!failed_.isOk()) return failed_;
    if (!in_scan_) return false;
    if (columns_done_ == header_.cols) {
      in_scan_ = false;
      return false;
    }
    column.clear();
    // Grows with the points read, not with what the header claims.
    column.reserve(std::min<size_t>(header_.rows, 4096));
    std::string_view line;
    bool have = false;
    for (uint32_t r = 0; r < header_.rows; ++r) {
      MESHFUSE_RETURN_IF_ERROR(remember(src_.peek(line, have)));
      if (!have) {
        const uint64_t done = uint64_t(columns_done_) * header_.rows + r;
        const uint64_t total = uint64_t(header_.cols) * header_.rows;
        return fail(src_.linesConsumed(),
                    "truncated: the file ends inside " + scanName(header_.index_in_file) +
                        " (header at line " + std::to_string(header_.header_line) + ") after " +
                        std::to_string(done) + " of " + std::to_string(total) + " points");
      }
      column.emplace_back();
      MESHFUSE_RETURN_IF_ERROR(parsePoint(line, column.back()));
      src_.consume();
    }
    ++columns_done_;
    return true;
  }

  uint64_t bytesRead() const override { return src_.bytesConsumed(); }

 private:
  Status fail(uint64_t line, const std::string& msg) {
    failed_ = Status::invalid(path_ + ": line " + std::to_string(line) + ": " + msg);
    return failed_;
  }
  Status remember(Status st) {
    if (!st.isOk()) failed_ = st;
    return st;
  }

  // The 10 header lines. For a scan after the first, a first line that is no column count is
  // reported as data after the previous scan.
  Status readHeader() {
    PtxScanHeader h;
    h.index_in_file = scans_;
    h.header_line = src_.linesConsumed() + 1;
    const std::string scan = scanName(scans_);
    const auto headerError = [&](uint64_t line, const std::string& msg) {
      if (scans_ > 0 && line == h.header_line)
        return fail(line, "data after " + scanName(scans_ - 1) + " is not a scan header: " + msg);
      return fail(line, scan + " header: " + msg);
    };
    static constexpr const char* kWhat[kHeaderLines] = {
        "column count",    "row count",      "scanner position", "scanner x axis",
        "scanner y axis",  "scanner z axis", "transform row 1",  "transform row 2",
        "transform row 3", "transform row 4"};
    uint64_t counts[2] = {0, 0};
    double values[kHeaderLines - 2][4] = {};
    for (int k = 0; k < kHeaderLines; ++k) {
      std::string_view line;
      bool have = false;
      MESHFUSE_RETURN_IF_ERROR(remember(src_.peek(line, have)));
      const uint64_t line_no = src_.linesConsumed() + 1;
      if (!have) {
        const std::string msg = "truncated: the file ends after " + std::to_string(k) + " of " +
                                std::to_string(kHeaderLines) + " header lines";
        if (scans_ > 0)
          return fail(src_.linesConsumed(),
                      "data after " + scanName(scans_ - 1) + " is not a full scan header: " + msg);
        return fail(src_.linesConsumed(), scan + " header: " + msg);
      }
      const int want = k < 2 ? 1 : k < 6 ? 3 : 4;
      std::string_view tokens[4];
      const int n = splitTokens(line, tokens, 4);
      if (n != want)
        return headerError(line_no, std::string(kWhat[k]) + ": " + std::to_string(want) +
                                        (want == 1 ? " value" : " values") + " expected, found " +
                                        std::to_string(n));
      if (k < 2) {
        if (parseNumber(tokens[0], counts[k]) != NumberParse::kOk)
          return headerError(line_no, std::string("bad ") + kWhat[k] + " " + quoted(tokens[0]) +
                                          " (a positive integer expected)");
        if (counts[k] == 0) return headerError(line_no, std::string(kWhat[k]) + " is 0");
        if (counts[k] > kMaxPoints)
          return headerError(
              line_no, std::string(kWhat[k]) + " " + std::to_string(counts[k]) + " is absurd");
        if (k == 1 && counts[0] * counts[1] > kMaxPoints)
          return headerError(line_no, "cols x rows = " + std::to_string(counts[0]) + " x " +
                                          std::to_string(counts[1]) +
                                          " points is more than 2^32-1 (absurd)");
      } else {
        for (int i = 0; i < want; ++i) {
          double& v = values[k - 2][i];
          if (parseNumber(tokens[i], v) != NumberParse::kOk || !std::isfinite(v))
            return headerError(line_no,
                               std::string("bad number ") + quoted(tokens[i]) + " in " + kWhat[k]);
        }
        if (k >= 6) {
          const double expected = k == 9 ? 1.0 : 0.0;
          if (values[k - 2][3] != expected)
            return headerError(line_no, std::string(kWhat[k]) + " ends in " + quoted(tokens[3]) +
                                            ", not " + (k == 9 ? "1" : "0") +
                                            " (the last column must be 0 0 0 1)");
        }
      }
      src_.consume();
    }
    h.cols = static_cast<uint32_t>(counts[0]);
    h.rows = static_cast<uint32_t>(counts[1]);
    h.scanner = {values[0][0], values[0][1], values[0][2]};
    for (int a = 0; a < 3; ++a) h.axes[a] = {values[1 + a][0], values[1 + a][1], values[1 + a][2]};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) h.transform[i][j] = values[4 + i][j];
    header_ = h;
    return Status::ok();
  }

  Status pointError(const std::string& msg) { return fail(src_.linesConsumed() + 1, msg); }

  Status parsePoint(std::string_view line, PtxPoint& p) {
    std::string_view tokens[7];
    const int n = splitTokens(line, tokens, 7);
    if (n != 4 && n != 7)
      return pointError("point line has " + std::to_string(n) +
                        " values (x y z intensity [r g b] expected)");
    if (values_per_point_ == 0) {
      values_per_point_ = n;
      first_point_line_ = src_.linesConsumed() + 1;
    } else if (n != values_per_point_) {
      return pointError("point line has " + std::to_string(n) + " values but " +
                        scanName(header_.index_in_file) + " has " +
                        std::to_string(values_per_point_) + " per point (from line " +
                        std::to_string(first_point_line_) + ")");
    }
    double xyz[3];
    for (int i = 0; i < 3; ++i) {
      const NumberParse r = parseNumber(tokens[i], xyz[i]);
      if (r == NumberParse::kBad) return pointError("bad number " + quoted(tokens[i]));
      if (r == NumberParse::kOutOfRange || !std::isfinite(xyz[i]))
        return pointError(std::string("NaN or infinite coordinate ") + "xyz"[i] + " " +
                          quoted(tokens[i]));
    }
    const NumberParse r = parseNumber(tokens[3], p.intensity);
    if (r == NumberParse::kBad) return pointError("bad number " + quoted(tokens[3]));
    if (r == NumberParse::kOutOfRange)
      return pointError("intensity " + quoted(tokens[3]) + " outside the float range");
    if (!std::isfinite(p.intensity))
      return pointError("NaN or infinite intensity " + quoted(tokens[3]));
    if (n == 7) {
      for (int i = 0; i < 3; ++i) {
        int c = 0;
        const NumberParse rc = parseNumber(tokens[4 + i], c);
        if (rc == NumberParse::kBad)
          return pointError("bad colour value " + quoted(tokens[4 + i]) +
                            " (an integer 0..255 expected)");
        if (rc == NumberParse::kOutOfRange || c < 0 || c > 255)
          return pointError("colour value " + quoted(tokens[4 + i]) + " outside 0..255");
        p.rgb[i] = static_cast<uint8_t>(c);
      }
    }
    p.valid = !(xyz[0] == 0 && xyz[1] == 0 && xyz[2] == 0);
    if (p.valid) p.position = toWorld(header_.transform, {xyz[0], xyz[1], xyz[2]});
    return Status::ok();
  }

  std::string path_;
  LineSource src_;
  Status failed_;  // sticky: once set, every call returns it
  PtxScanHeader header_;
  bool in_scan_ = false;
  uint32_t scans_ = 0;  // headers read
  uint32_t columns_done_ = 0;
  int values_per_point_ = 0;  // 4 or 7, set by the scan's first point line
  uint64_t first_point_line_ = 0;
  std::vector<PtxPoint> skipped_;
};

// ---- shortest round-trip decimals ----
//
// std::to_chars(v, chars_format::fixed) without a precision writes the shortest decimal that
// reads back as v (C++ [charconv.to.chars]: the fewest digits; among those, the one nearest to
// v; remaining ties to even). libstdc++ finds it with Ryu; with the four numbers of a point
// line that took more time than everything else the scan simulator does per point. For the
// magnitudes scans hold the same digits come from exact integer arithmetic, without loops over
// digits or divisions by variables: v = 4m / 2^shift exactly, so at the decimal scale 10^p
// that gives exactly 17 significant digits (9 for float), v and the ends of its rounding
// interval (v -+ half an ulp, the lower half gap halved at a power of two; closed for even m,
// as round-to-nearest-even reads them back as v) are a 128-bit (64-bit) product shifted right
// by `shift`. The shortest decimal is the multiple of the largest power of ten inside that
// interval nearest to v (ties to even). v's digits are made eight at a time (SWAR, as in
// D. Lemire, "Converting integers to fixed-digit representations quickly", 2021) and placed
// with fixed-size copies; the common cases decide without branches on the data. The writer
// decomposes the four numbers of a line before finishing any, so that their dependency chains
// overlap. Outside those magnitudes (and for 0) it calls std::to_chars. A program comparing
// the two over every float in range and 2e8 doubles (random bits, uniform values, short
// decimals and their neighbours, powers of two and ten) found no difference; the scansim test
// compares them on a PTX file.

static_assert(std::endian::native == std::endian::little, "eightDigits puts the first digit low");

constexpr uint64_t kPow10[20] = {1ull,
                                 10ull,
                                 100ull,
                                 1000ull,
                                 10000ull,
                                 100000ull,
                                 1000000ull,
                                 10000000ull,
                                 100000000ull,
                                 1000000000ull,
                                 10000000000ull,
                                 100000000000ull,
                                 1000000000000ull,
                                 10000000000000ull,
                                 100000000000000ull,
                                 1000000000000000ull,
                                 10000000000000000ull,
                                 100000000000000000ull,
                                 1000000000000000000ull,
                                 10000000000000000000ull};

// 10^(i - 3) for i in [0, 18]: exact from 10^0 on; 0.1, 0.01 and 0.001 round up, so a double
// compares >= them exactly when it is >= the power of ten itself.
constexpr double kPow10Double[19] = {1e-3, 1e-2, 1e-1, 1e0,  1e1,  1e2,  1e3,  1e4,  1e5, 1e6,
                                     1e7,  1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15};

__extension__ typedef unsigned __int128 Uint128;  // a GCC and Clang extension

constexpr uint64_t kZeroChars = 0x3030303030303030ull;  // "00000000"

// The eight decimal digits of x < 1e8 (with leading zeros) as ASCII, first digit in the low
// byte.
[[gnu::always_inline]] inline uint64_t eightDigits(uint64_t x) {
  const uint64_t merged = (x / 10000) | ((x % 10000) << 32);
  const uint64_t top = ((merged * 10486) >> 20) & ((uint64_t(0x7f) << 32) | 0x7f);
  const uint64_t bottom = merged - 100 * top;
  const uint64_t hundreds = (bottom << 16) + top;
  uint64_t tens = (hundreds * 103) >> 10;
  tens &= (uint64_t(0xf) << 48) | (uint64_t(0xf) << 32) | (uint64_t(0xf) << 16) | 0xf;
  tens += (hundreds - 10 * tens) << 8;
  return tens | 0x3030303030303030ull;
}

// Fixed notation of +-digits * 10^exponent (1 <= digits < 1e18, not a multiple of 10; -19 <=
// exponent <= 16), as std::to_chars writes it. Stores up to 48 bytes at out (the caller's
// buffer has that room); returns the end of the number.
char* writeFixedDecimal(char* out, bool negative, uint64_t digits, int exponent) {
  // The 24 digit places of `digits` with leading zeros, then a tail the 24-byte copies read.
  char chars[48];
  const uint64_t high = digits / 100000000, top = high / 100000000;
  const uint64_t words[6] = {eightDigits(top),
                             eightDigits(high - top * 100000000),
                             eightDigits(digits - high * 100000000),
                             kZeroChars,
                             kZeroChars,
                             kZeroChars};
  std::memcpy(chars, words, sizeof chars);
  const int bits = 64 - std::countl_zero(digits);
  int n = (bits * 1233) >> 12;  // the number of digits: this or one more
  n += digits >= kPow10[n];
  *out = '-';
  out += negative;
  if (exponent >= 0) {  // an integer: the digits, then zeros
    std::memcpy(out, chars + 24 - n, 24);
    std::memset(out + n, '0', 16);
    return out + n + exponent;
  }
  // With at least one digit before the point, taken from the leading zeros: 0.0012.
  const int f = -exponent;
  const int shown = std::max(n, f + 1);
  const int whole = shown - f;
  std::memcpy(out, chars + 24 - shown, 24);
  out[whole] = '.';
  std::memcpy(out + whole + 1, chars + 24 - f, 24);
  return out + shown + 1;
}

// The digits of the shortest decimal when two or more digits are dropped (short decimals such
// as 0.25 or 1.5): the multiple of the largest power of ten in [c_lo, c_hi] nearest to
// v = iv + fv / 2^shift, ties to even; `j` is set to that power.
uint64_t shortestDigitsDropping(uint64_t c_lo, uint64_t c_hi, uint64_t iv, uint64_t fv, int shift,
                                int& j) {
  // Drop digits while the interval still holds a multiple of the next power of ten; keep
  // v = t 10^j + r (+ fv / 2^shift) on the way.
  uint64_t t = iv, r = 0, unit = 1;
  j = 0;
  while (true) {
    const uint64_t l = (c_lo + 9) / 10, h = c_hi / 10;
    if (l > h) break;
    c_lo = l;
    c_hi = h;
    const uint64_t q = t / 10;
    r += (t - 10 * q) * unit;
    t = q;
    unit *= 10;
    ++j;
  }
  const Uint128 rest = (Uint128(r) << shift) | fv;
  const Uint128 half = Uint128(unit) << (shift - 1);
  const uint64_t up = rest > half || (rest == half && (t & 1));
  return std::clamp(t + up, c_lo, c_hi);
}

// A number on its way to its shortest decimal: v = iv + fv / 2^shift at scale 10^p, iv with
// exactly `digits` digits, which `chars` holds ending at place 24 (then a tail); the integers
// of v's rounding interval are [c_lo, c_hi]; last3 = iv mod 1000.
struct DecimalParts {
  char chars[48];
  uint64_t c_lo, c_hi, iv, fv;
  uint32_t last3;
  int digits, shift, p;
  bool negative;
};

// The ends of the rounding interval [v - lo_gap, v + hi_gap] (gaps in units of 2^-shift of the
// scale) as the integers inside it; closed for an even mantissa.
inline void intervalIntegers(DecimalParts& d, uint64_t lo_gap, uint64_t hi_gap, bool closed) {
  const uint64_t mask = (uint64_t(1) << d.shift) - 1;
  const uint64_t up = d.fv + hi_gap;  // both < 2^61
  d.c_hi = d.iv + (up >> d.shift) - ((up & mask) == 0 && !closed);
  const auto down = static_cast<int64_t>(d.fv) - static_cast<int64_t>(lo_gap);
  d.c_lo = d.iv + static_cast<uint64_t>(down >> d.shift) +
           ((static_cast<uint64_t>(down) & mask) != 0 || !closed);
}

// The shortest decimal of `d` in fixed notation (stores up to 48 bytes at out). The interval
// is narrow (at most 22 units at the scale for doubles, 120 for floats), so the common case
// for measured values - up to two digits to drop - needs only iv's last three digits: with
// iv - last3 (a multiple of 1000) taken away, and 1000 added to stay positive, everything is a
// small integer. It is decided by selection, not branches (the data makes them unpredictable),
// and reuses iv's characters: the result is iv, iv / 10 or iv / 100, maybe plus one, and that
// never carries (it would end in 0, and then a shorter decimal would lie in the interval).
inline char* finishShortest(char* out, const DecimalParts& d) {
  const uint32_t r = d.last3 + 1000;
  const auto lo = static_cast<uint32_t>(r + (d.c_lo - d.iv));  // c_lo - iv >= -61
  const auto hi = static_cast<uint32_t>(r + (d.c_hi - d.iv));
  const uint32_t l1 = (lo + 9) / 10, h1 = hi / 10, l2 = (lo + 99) / 100, h2 = hi / 100;
  const bool drop1 = l1 <= h1, drop2 = l2 <= h2;  // drop2 implies drop1
  const int j = drop1 + drop2;
  const int f = d.p - j;  // digits after the point
  if (((lo + 999) / 1000 <= hi / 1000) | (f < 1)) [[unlikely]] {
    int jj = 0;
    const uint64_t digits = shortestDigitsDropping(d.c_lo, d.c_hi, d.iv, d.fv, d.shift, jj);
    return writeFixedDecimal(out, d.negative, digits, jj - d.p);
  }
  // Nearest multiple of 10^j: at 10^0 the fraction against one half, at 10^j the last j
  // digits against 5 10^(j - 1) (fv breaks the tie but for fv = 0: then to even).
  const uint64_t half = uint64_t(1) << (d.shift - 1);
  const uint32_t up0 = (d.fv > half) | ((d.fv == half) & r);
  const uint32_t t1 = r / 10, r1 = r - 10 * t1, t2 = r / 100, r2 = r - 100 * t2;
  const uint32_t up1 = (r1 > 5) | ((r1 == 5) & ((d.fv != 0) | t1));
  const uint32_t up2 = (r2 > 50) | ((r2 == 50) & ((d.fv != 0) | t2));
  const uint32_t inc0 = std::min(std::max(r + (up0 & 1), lo), hi) - r;
  const uint32_t inc1 = std::min(std::max(t1 + (up1 & 1), l1), h1) - t1;
  const uint32_t inc2 = std::min(std::max(t2 + (up2 & 1), l2), h2) - t2;
  const uint32_t inc = drop2 ? inc2 : (drop1 ? inc1 : inc0);  // 0 or 1
  const int n = d.digits - j, end = 24 - j;
  // With at least one digit before the point, taken from the leading zeros: 0.0012.
  const int shown = std::max(n, f + 1), whole = shown - f;
  *out = '-';
  out += d.negative;
  std::memcpy(out, d.chars + end - shown, 24);
  out[whole] = '.';
  std::memcpy(out + whole + 1, d.chars + end - f, 24);
  out[shown] = static_cast<char>(out[shown] + inc);
  return out + shown + 1;
}

// The first half of shortestFixed: false unless 1e-2 <= |v| < 1e15.
inline bool decomposeDecimal(double v, DecimalParts& d) {
  const double a = std::fabs(v);
  if (!(a >= 1e-2 && a < 1e15)) return false;
  const auto bits = std::bit_cast<uint64_t>(v);
  const int be = static_cast<int>((bits >> 52) & 0x7ff);
  const uint64_t frac = bits & ((uint64_t(1) << 52) - 1);
  const uint64_t m = frac | (uint64_t(1) << 52);
  d.shift = 1077 - be;                        // v = 4m / 2^shift, shift in [5, 61]
  const int k = ((be - 1023) * 78913) >> 18;  // floor(log10 a) or one less, in [-2, 14]
  d.p = 16 - k - (a >= kPow10Double[k + 4]);  // v 10^p in [1e16, 1e17): 17 digits; p <= 18
  const uint64_t scale = kPow10[d.p];
  const Uint128 x = Uint128(scale) * (4 * m);
  d.iv = static_cast<uint64_t>(x >> d.shift);
  d.fv = static_cast<uint64_t>(x) & ((uint64_t(1) << d.shift) - 1);
  // Half an ulp is 2 scale in these units (a quarter below a power of two).
  intervalIntegers(d, frac == 0 ? scale : 2 * scale, 2 * scale, (m & 1) == 0);
  d.digits = 17;
  d.negative = v < 0;
  const uint64_t top = d.iv / kPow10[16], high = d.iv / kPow10[8];
  const uint64_t low = d.iv - high * kPow10[8];
  d.last3 = static_cast<uint32_t>(low % 1000);
  const uint64_t words[6] = {(kZeroChars >> 8) | ((0x30 + top) << 56),
                             eightDigits(high - top * kPow10[8]),
                             eightDigits(low),
                             kZeroChars,
                             kZeroChars,
                             kZeroChars};
  std::memcpy(d.chars, words, sizeof d.chars);
  return true;
}

// The first half of shortestFixed: false unless 1e-2 <= |v| < 1e7.
inline bool decomposeDecimal(float v, DecimalParts& d) {
  const float a = std::fabs(v);
  if (!(a >= 1e-2f && a < 1e7f)) return false;
  const auto bits = std::bit_cast<uint32_t>(v);
  const int be = static_cast<int>((bits >> 23) & 0xff);
  const uint64_t frac = bits & ((uint32_t(1) << 23) - 1);
  const uint64_t m = frac | (uint64_t(1) << 23);
  d.shift = 152 - be;                                // v = 4m / 2^shift, shift in [2, 32]
  const int k = ((be - 127) * 78913) >> 18;          // floor(log10 a) or one less, in [-3, 6]
  d.p = 8 - k - (double(a) >= kPow10Double[k + 4]);  // v 10^p in [1e8, 1e9): 9 digits
  const uint64_t scale = kPow10[d.p];
  const uint64_t x = scale * (4 * m);  // < 2^26 1e10 < 2^63
  d.iv = x >> d.shift;
  d.fv = x & ((uint64_t(1) << d.shift) - 1);
  intervalIntegers(d, frac == 0 ? scale : 2 * scale, 2 * scale, (m & 1) == 0);
  d.digits = 9;
  d.negative = v < 0;
  const uint64_t top = d.iv / kPow10[8];
  const uint64_t low = d.iv - top * kPow10[8];
  d.last3 = static_cast<uint32_t>(low % 1000);
  const uint64_t words[6] = {kZeroChars,       (kZeroChars >> 8) | ((0x30 + top) << 56),
                             eightDigits(low), kZeroChars,
                             kZeroChars,       kZeroChars};
  std::memcpy(d.chars, words, sizeof d.chars);
  return true;
}

// std::to_chars(out, ..., v, chars_format::fixed) for 1e-2 <= |v| < 1e15 (doubles) or 1e7
// (floats), storing up to 48 bytes at out; nullptr otherwise. A caller with several numbers
// gets them faster by decomposing all first and then finishing each: their dependency chains
// (multiplications one after another) then overlap.
template <typename T>
char* shortestFixed(char* out, T v) {
  DecimalParts d;
  return decomposeDecimal(v, d) ? finishShortest(out, d) : nullptr;
}

// ---- fixed decimals ----
//
// PtxWriteOptions::fixed_decimals: std::printf("%.*f", D, v) without printf. printf (and
// std::to_chars with a precision) round v's exact binary value to the nearest multiple of
// 10^-D, ties to even, so q = |v| 10^D rounded must be exact too: 0.0078125, an exact tie at 6
// decimals, gives 0.007812, and 0.9999995 (0.99999950000000004 in binary) gives 1.000000.
// Almost always the double product fl(|v| 10^D) rounded to an integer is q (see
// scaledToInteger); the rest - products that land on a half-integer, |v| 10^D >= 2^51 - take
// the exact way, v = m 2^e and m 10^D as a 128-bit integer shifted right by -e. Then q's
// eight digit places (or its integer part and its D decimals, for larger q) are made eight
// digits at a time (eightDigits above) in registers and stored with fixed-size copies; no loop
// over digits, no division by a variable (D is a template parameter). For |v| >= 1e16 / 10^D
// (q of 17 digits or more) the writer calls std::to_chars(fixed, D), the same characters. A
// program comparing putFixedDecimals with printf for every D over 1e8 doubles (random bits,
// random magnitudes, (n + 1/2) 10^-D and its neighbours, dyadic values) found no difference;
// the PTX tests compare them through the writer.

// |v| 10^D rounded to the nearest integer (ties to even) as q, exactly, for |v| < 1e16 / 10^D:
// then q < 1e16. False for larger magnitudes, infinities and NaN.
template <int D>
bool scaledToIntegerExact(double v, uint64_t& q) {
  static_assert(D >= 1 && D <= 8);
  constexpr double kLimit = 1e16 / double(kPow10[D]);  // exact: 1e15 .. 1e8
  if (!(std::fabs(v) < kLimit)) return false;
  const auto bits = std::bit_cast<uint64_t>(v);
  const int be = static_cast<int>((bits >> 52) & 0x7ff);
  const uint64_t frac = bits & ((uint64_t(1) << 52) - 1);
  // |v| = m 2^-shift, shift >= 3 (|v| < 1e15 < 2^50), and x = m 10^D < 2^80.
  const uint64_t m = be ? frac | (uint64_t(1) << 52) : frac;
  const int shift = 1075 - std::max(be, 1);
  const Uint128 x = Uint128(m) * kPow10[D];
  if (shift > 81) {  // |v| 10^D < 2^80 / 2^82: rounds to 0
    q = 0;
    return true;
  }
  // Adding half - 1, plus 1 when the kept part is odd, rounds half to even.
  const Uint128 half = Uint128(1) << (shift - 1);
  const uint64_t odd = static_cast<uint64_t>(x >> shift) & 1;
  q = static_cast<uint64_t>((x + (half - 1) + odd) >> shift);
  return true;
}

// The same, faster for |v| 10^D < 2^51: x = fl(|v| 10^D) lies on the same side as the exact
// product of every half-integer (they are doubles there, and rounding is monotonic), unless x
// is one: so x rounded to an integer (adding and taking away 1.5 2^52 rounds half to even) is
// the exact product rounded, except when x is a half-integer, which goes the exact way.
template <int D>
[[gnu::always_inline]] inline bool scaledToInteger(double v, uint64_t& q) {
  const double x = std::fabs(v) * double(kPow10[D]);
  if (x < 0x1p51) [[likely]] {  // false for NaN
    const double n = (x + 0x1.8p52) - 0x1.8p52;
    if (std::fabs(x - n) != 0.5) [[likely]] {  // x - n is exact
      q = static_cast<uint64_t>(n);
      return true;
    }
  }
  return scaledToIntegerExact<D>(v, q);
}

// The number of decimal digits of x < 1e8 (1 for 0).
[[gnu::always_inline]] inline int digitCount(uint64_t x) {
  x |= 1;  // the same count (powers of ten are even), and no special case for 0
  const int bits = 64 - std::countl_zero(x);
  const int n = (bits * 1233) >> 12;  // this or one more
  return n + (x >= kPow10[n]);
}

// Stores the digits of x < 1e8 without leading zeros (8 bytes); returns their end.
[[gnu::always_inline]] inline char* putDigits(char* out, uint64_t x) {
  const int n = digitCount(x);
  const uint64_t w = eightDigits(x) >> (8 * (8 - n));
  std::memcpy(out, &w, 8);
  return out + n;
}

// std::printf("%.*f", D, v) at out (stores up to 26 bytes); nullptr when |v| >= 1e16 / 10^D
// (or v is not finite) and nothing is stored.
template <int D>
[[gnu::always_inline]] inline char* putFixedDecimals(char* out, double v) {
  uint64_t q;
  if (!scaledToInteger<D>(v, q)) [[unlikely]]
    return nullptr;
  *out = '-';
  out += std::signbit(v);  // as printf: -0.000000 for a negative value that rounds to zero
  if constexpr (D < 8) {
    if (q < kPow10[8]) [[likely]] {  // |v| < 100 for D = 6: q's eight digit places
      const uint64_t w = eightDigits(q);
      const int shown = std::max(digitCount(q), D + 1);  // at least 0.xxx
      const int whole = shown - D;
      const uint64_t head = w >> (8 * (8 - shown));  // the shown digits
      std::memcpy(out, &head, 8);
      out[whole] = '.';
      const uint64_t tail = w >> (8 * (8 - D));  // the last D digits
      std::memcpy(out + whole + 1, &tail, 8);
      return out + shown + 1;
    }
  }
  const uint64_t whole = q / kPow10[D], part = q - whole * kPow10[D];
  if (whole < kPow10[8]) {
    out = putDigits(out, whole);
  } else {  // whole < 1e16 / 10^D <= 1e15: digits above eight, then eight
    const uint64_t top = whole / kPow10[8];
    out = putDigits(out, top);
    const uint64_t w = eightDigits(whole - top * kPow10[8]);
    std::memcpy(out, &w, 8);
    out += 8;
  }
  *out++ = '.';
  // The last D of part's eight digit places (leading zeros kept): 0.000012.
  const uint64_t w = eightDigits(part) >> (8 * (8 - D));
  std::memcpy(out, &w, 8);
  return out + D;
}

// ---- writer ----

// Flushed once it holds kWriteBuffer bytes; the slack takes the one header or point written
// after the check (a header is 28 numbers of at most 24 characters; a point line with fixed
// decimals up to 3 x 319 + 49 characters and the colour, for coordinates near 1e308), plus the
// 8-byte stores past a number's end.
constexpr size_t kWriteBuffer = size_t(1) << 20;
constexpr size_t kWriteSlack = 4096;

class PtxFileWriter final : public PtxWriter {
 public:
  PtxFileWriter(std::string path, std::string tmp, FILE* file, const PtxWriteOptions& options)
      : path_(std::move(path)),
        tmp_(std::move(tmp)),
        file_(file),
        rgb_(options.rgb),
        decimals_(options.fixed_decimals.value_or(0)) {
    buf_.resize(kWriteBuffer + kWriteSlack);
  }
  PtxFileWriter(const PtxFileWriter&) = delete;
  PtxFileWriter& operator=(const PtxFileWriter&) = delete;
  ~PtxFileWriter() override {
    if (file_) std::fclose(file_);
    if (!committed_) std::remove(tmp_.c_str());
  }

  Status beginScan(const PtxScanHeader& h) override {
    MESHFUSE_RETURN_IF_ERROR(usable());
    if (in_scan_ && columns_written_ < header_.cols)
      return invalid(scanName(scans_ - 1) + " has " + std::to_string(columns_written_) + " of " +
                     std::to_string(header_.cols) + " columns; it must be complete first");
    if (h.cols == 0 || h.rows == 0 || uint64_t(h.cols) * h.rows > kMaxPoints)
      return invalid("cols x rows = " + std::to_string(h.cols) + " x " + std::to_string(h.rows) +
                     " (each at least 1, at most 2^32-1 points)");
    bool finite = isFinite(h.scanner);
    for (const Vec3& a : h.axes) finite = finite && isFinite(a);
    for (const auto& row : h.transform)
      for (double v : row) finite = finite && std::isfinite(v);
    if (!finite) return invalid("header with a NaN or infinite number");
    for (int i = 0; i < 4; ++i)
      if (h.transform[i][3] != (i == 3 ? 1.0 : 0.0))
        return invalid("transform's last column is not 0 0 0 1");
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double d = 0;
        for (int k = 0; k < 3; ++k) d += h.transform[i][k] * h.transform[j][k];
        if (std::abs(d - (i == j ? 1.0 : 0.0)) > 1e-9)
          return invalid("transform is not rigid (rotation rows not orthonormal)");
      }
    header_ = h;
    in_scan_ = true;
    columns_written_ = 0;
    ++scans_;

    put(h.cols);
    newline();
    put(h.rows);
    newline();
    putVec(h.scanner);
    for (const Vec3& a : h.axes) putVec(a);
    for (const auto& row : h.transform) {
      for (int j = 0; j < 4; ++j) {
        if (j) blank();
        put(row[j]);
      }
      newline();
    }
    return flushIfFull();
  }

  Status writeColumn(const std::vector<PtxPoint>& column) override {
    MESHFUSE_RETURN_IF_ERROR(usable());
    if (!in_scan_ || columns_written_ == header_.cols)
      return invalid("writeColumn without a scan that needs one (call beginScan)");
    if (column.size() != header_.rows)
      return invalid("column of " + std::to_string(column.size()) + " points, the scan has " +
                     std::to_string(header_.rows) + " rows");
    if (decimals_ > 0) {  // 1 .. 8, checked by create()
      using Fixed = Status (PtxFileWriter::*)(const std::vector<PtxPoint>&);
      static constexpr Fixed kFixed[PtxWriteOptions::kMaxFixedDecimals] = {
          &PtxFileWriter::writeFixedColumn<1>, &PtxFileWriter::writeFixedColumn<2>,
          &PtxFileWriter::writeFixedColumn<3>, &PtxFileWriter::writeFixedColumn<4>,
          &PtxFileWriter::writeFixedColumn<5>, &PtxFileWriter::writeFixedColumn<6>,
          &PtxFileWriter::writeFixedColumn<7>, &PtxFileWriter::writeFixedColumn<8>};
      return (this->*kFixed[decimals_ - 1])(column);
    }
    MESHFUSE_RETURN_IF_ERROR(prepareColumn(
        column, [&](const Vec3& world) { return toLocal(world); },
        [](const Vec3& local) {
          return local == Vec3{0, 0, 0};
        },
        [] { return std::string("point at the scanner would read back as no return"); }));
    for (size_t r = 0; r < column.size(); ++r) {
      const PtxPoint& p = column[r];
      if (!p.valid) {
        putNoReturn();
      } else {
        const Vec3& local = local_[r];
        DecimalParts parts[4];
        if (decomposeDecimal(local.x, parts[0]) & decomposeDecimal(local.y, parts[1]) &
            decomposeDecimal(local.z, parts[2]) & decomposeDecimal(p.intensity, parts[3])) {
          char* out = buf_.data() + used_;
          for (int i = 0; i < 4; ++i) {
            out = finishShortest(out, parts[i]);
            *out++ = ' ';
          }
          used_ = static_cast<size_t>(out - buf_.data()) - 1;
        } else {
          put(local.x);
          blank();
          put(local.y);
          blank();
          put(local.z);
          blank();
          put(p.intensity);
        }
        putRgbAndNewline(p);
      }
      MESHFUSE_RETURN_IF_ERROR(flushIfFull());
    }
    ++columns_written_;
    return Status::ok();
  }

  Status commit() override {
    MESHFUSE_RETURN_IF_ERROR(usable());
    if (scans_ == 0) return invalid("no scan written");
    if (columns_written_ < header_.cols)
      return invalid(scanName(scans_ - 1) + " has " + std::to_string(columns_written_) + " of " +
                     std::to_string(header_.cols) + " columns");
    MESHFUSE_RETURN_IF_ERROR(flush());
    FILE* f = file_;
    file_ = nullptr;
    if (std::fclose(f) != 0)
      return failed_ = Status::ioError(path_ + ": write failed: " + std::strerror(errno));
    std::error_code ec;
    std::filesystem::rename(tmp_, path_, ec);
    if (ec) return failed_ = Status::ioError(path_ + ": cannot rename into place: " + ec.message());
    committed_ = true;
    return Status::ok();
  }

 private:
  Status invalid(const std::string& msg) const { return Status::invalid(path_ + ": " + msg); }
  Status notFinite(size_t r) const {
    return invalid("column " + std::to_string(columns_written_) + " row " + std::to_string(r) +
                   ": NaN or infinite point");
  }
  static bool finite(const PtxPoint& p) {
    return isFinite(p.position) && std::isfinite(p.intensity);
  }

  // Checks a column before anything is written, so a refused column leaves the file as it
  // was, and keeps its local coordinates in local_ (one column's worth): local_of(world) for
  // each valid point; a point whose local coordinates would read back as no return
  // (no_return(local)) is refused with why().
  template <typename LocalOf, typename NoReturn, typename Why>
  Status prepareColumn(const std::vector<PtxPoint>& column, LocalOf&& local_of,
                       NoReturn&& no_return, Why&& why) {
    local_.resize(column.size());
    for (size_t r = 0; r < column.size(); ++r) {
      const PtxPoint& p = column[r];
      if (!p.valid) continue;
      if (!finite(p)) [[unlikely]]
        return notFinite(r);
      local_[r] = local_of(p.position);
      if (no_return(local_[r]))
        return invalid("column " + std::to_string(columns_written_) + " row " + std::to_string(r) +
                       ": " + why());
    }
    return Status::ok();
  }

  // writeColumn with PtxWriteOptions::fixed_decimals = D. The local coordinates are the plain
  // (world - t) R^T: refining them against the reader's toWorld (as toLocal does) would move
  // them by about 1e-9 m at most, far below the 0.5 10^-D of the rounding that follows.
  template <int D>
  Status writeFixedColumn(const std::vector<PtxPoint>& column) {
    MESHFUSE_RETURN_IF_ERROR(prepareColumn(
        column, [&](const Vec3& world) { return rotateBack(world - translation()); },
        [](const Vec3& local) { return roundsToZero<D>(local); },
        [] {
          return "point within 0.5e-" + std::to_string(D) +
                 " of the scanner on each axis: its local coordinates round to 0 0 0 at " +
                 std::to_string(D) + " decimals and would read back as no return";
        }));
    for (size_t r = 0; r < column.size(); ++r) {
      const PtxPoint& p = column[r];
      if (!p.valid) {
        putNoReturn();
      } else {
        const Vec3& local = local_[r];
        char* out = buf_.data() + used_;
        out = putFixed<D>(out, local.x);
        *out++ = ' ';
        out = putFixed<D>(out, local.y);
        *out++ = ' ';
        out = putFixed<D>(out, local.z);
        *out++ = ' ';
        out = putFixed<D>(out, double(p.intensity));
        used_ = static_cast<size_t>(out - buf_.data());
        putRgbAndNewline(p);
      }
      MESHFUSE_RETURN_IF_ERROR(flushIfFull());
    }
    ++columns_written_;
    return Status::ok();
  }

  // Inlined, so that a line is one block and the four numbers' dependency chains overlap.
  template <int D>
  [[gnu::always_inline]] char* putFixed(char* out, double v) {
    if (char* e = putFixedDecimals<D>(out, v)) [[likely]]
      return e;
    return putFixedSlow(out, v, D);
  }
  // std::to_chars(fixed, decimals) for magnitudes past putFixedDecimals' range (1e16 / 10^D).
  [[gnu::noinline]] char* putFixedSlow(char* out, double v, int decimals) {
    const auto res =
        std::to_chars(out, buf_.data() + buf_.size(), v, std::chars_format::fixed, decimals);
    assert(res.ec == std::errc());
    return res.ptr;
  }

  // Whether all of l's coordinates print as (-)0.000... with D decimals.
  template <int D>
  static bool roundsToZero(const Vec3& l) {
    constexpr double kUnit = 1.0 / double(kPow10[D]);  // above half a unit: never 0
    if (!(std::max({std::fabs(l.x), std::fabs(l.y), std::fabs(l.z)}) < kUnit)) return false;
    uint64_t q[3] = {0, 0, 0};  // |l| < 10^-D: always set
    for (int i = 0; i < 3; ++i) scaledToInteger<D>(l[i], q[i]);
    return (q[0] | q[1] | q[2]) == 0;
  }

  void putNoReturn() {
    const std::string_view none = rgb_ ? "0 0 0 0 0 0 0\n" : "0 0 0 0\n";
    std::memcpy(buf_.data() + used_, none.data(), none.size());
    used_ += none.size();
  }
  void putRgbAndNewline(const PtxPoint& p) {
    if (rgb_) {
      // " r g b" from a table: each entry a blank and up to three digits, and its length.
      static constexpr auto kColour = [] {
        std::array<std::array<char, 5>, 256> t{};
        for (int c = 0; c < 256; ++c) {
          int n = 0;
          t[c][n++] = ' ';
          if (c >= 100) t[c][n++] = static_cast<char>('0' + c / 100);
          if (c >= 10) t[c][n++] = static_cast<char>('0' + c / 10 % 10);
          t[c][n++] = static_cast<char>('0' + c % 10);
          t[c][4] = static_cast<char>(n);
        }
        return t;
      }();
      char* out = buf_.data() + used_;
      for (uint8_t c : p.rgb) {
        std::memcpy(out, kColour[c].data(), 4);
        out += kColour[c][4];
      }
      used_ = static_cast<size_t>(out - buf_.data());
    }
    newline();
  }
  Status usable() const {
    if (!failed_.isOk()) return failed_;
    if (committed_) return invalid("already committed");
    return Status::ok();
  }

  // Row-vector convention: world = local * R + t, so local = (world - t) * R^T. Rounding
  // in that product and in the reader's toWorld can add up to ~1e-9 m when local coordinates
  // reach 1e6 m; two steps of iterative refinement against toWorld itself bring the round trip
  // down to the spacing of doubles (~1e-10 m at 1e6 m).
  Vec3 toLocal(const Vec3& w) const {
    Vec3 local = rotateBack(w - translation());
    double best = roundTripError(local, w);
    for (int step = 0; step < 2 && best > 0; ++step) {
      const Vec3 refined = local + rotateBack(w - toWorld(header_.transform, local));
      const double e = roundTripError(refined, w);
      if (e >= best) break;
      local = refined;
      best = e;
    }
    return local;
  }
  Vec3 translation() const {
    return {header_.transform[3][0], header_.transform[3][1], header_.transform[3][2]};
  }
  Vec3 rotateBack(const Vec3& d) const {
    const auto& m = header_.transform;
    return {d.x * m[0][0] + d.y * m[0][1] + d.z * m[0][2],
            d.x * m[1][0] + d.y * m[1][1] + d.z * m[1][2],
            d.x * m[2][0] + d.y * m[2][1] + d.z * m[2][2]};
  }
  double roundTripError(const Vec3& local, const Vec3& w) const {
    const Vec3 e = toWorld(header_.transform, local) - w;
    return std::max({std::abs(e.x), std::abs(e.y), std::abs(e.z)});
  }

  // Shortest round-trip digits; plain decimals for everyday magnitudes (100000, not 1e+05),
  // exponents only for the very small and the very large. shortestFixed writes the same
  // characters as std::to_chars for the magnitudes scans mostly hold, faster.
  void put(double v) {
    if (char* end = shortestFixed(buf_.data() + used_, v)) {
      used_ = static_cast<size_t>(end - buf_.data());
      return;
    }
    const double a = std::abs(v);
    const auto fmt =
        v == 0 || (a >= 1e-5 && a < 1e15) ? std::chars_format::fixed : std::chars_format::general;
    char* p = buf_.data() + used_;
    const auto res = std::to_chars(p, buf_.data() + buf_.size(), v, fmt);
    assert(res.ec == std::errc());
    used_ = static_cast<size_t>(res.ptr - buf_.data());
  }
  void put(float v) {
    if (char* end = shortestFixed(buf_.data() + used_, v)) {
      used_ = static_cast<size_t>(end - buf_.data());
      return;
    }
    const float a = std::abs(v);
    const auto fmt =
        v == 0 || (a >= 1e-5f && a < 1e7f) ? std::chars_format::fixed : std::chars_format::general;
    char* p = buf_.data() + used_;
    const auto res = std::to_chars(p, buf_.data() + buf_.size(), v, fmt);
    assert(res.ec == std::errc());
    used_ = static_cast<size_t>(res.ptr - buf_.data());
  }
  void put(unsigned v) {
    char* p = buf_.data() + used_;
    used_ = static_cast<size_t>(std::to_chars(p, buf_.data() + buf_.size(), v).ptr - buf_.data());
  }
  void putVec(const Vec3& v) {
    put(v.x);
    blank();
    put(v.y);
    blank();
    put(v.z);
    newline();
  }
  void blank() { buf_[used_++] = ' '; }
  void newline() { buf_[used_++] = '\n'; }

  Status flushIfFull() { return used_ >= kWriteBuffer ? flush() : Status::ok(); }
  Status flush() {
    if (used_ > 0 && std::fwrite(buf_.data(), 1, used_, file_) != used_)
      return failed_ = Status::ioError(path_ + ": write failed: " + std::strerror(errno));
    used_ = 0;
    return Status::ok();
  }

  std::string path_, tmp_;
  FILE* file_;
  bool rgb_;
  int decimals_;  // PtxWriteOptions::fixed_decimals, 0 for shortest digits
  std::vector<char> buf_;
  size_t used_ = 0;
  std::vector<Vec3> local_;  // the column being written, in scanner-local coordinates
  Status failed_;
  bool committed_ = false;
  PtxScanHeader header_;
  bool in_scan_ = false;
  uint32_t scans_ = 0;
  uint32_t columns_written_ = 0;
};

// One scan of the reader as a ScanMesh (see readPtxScans in ptx.h).
// `max_points` bounds what the file can still hold (a point line takes at least 8 bytes), so
// a header's claim reserves no more memory than the file's size justifies.
Result<ScanMesh> readScanMesh(PtxReader& reader, const PtxScanHeader& h, const std::string& path,
                              uint64_t max_points, std::vector<PtxPoint>& column) {
  ScanMesh mesh = ptxScanShell(h, path);
  std::vector<float> intensity;
  std::vector<uint8_t> rgb[3];
  std::vector<uint32_t> column_major;  // the file's order
  const size_t expected = std::min<uint64_t>(uint64_t(h.cols) * h.rows, max_points);
  column_major.reserve(expected);
  mesh.positions.reserve(expected);
  mesh.source_index.reserve(expected);
  intensity.reserve(expected);
  if (h.has_rgb)
    for (auto& c : rgb) c.reserve(expected);
  uint32_t c = 0;
  while (true) {
    Result<bool> more = reader.nextColumn(column);
    if (!more.isOk()) return more.status();
    if (!*more) break;
    for (uint32_t r = 0; r < h.rows; ++r) {
      const PtxPoint& p = column[r];
      if (!p.valid) {
        column_major.push_back(kNoIndex);
        continue;
      }
      column_major.push_back(mesh.vertexCount());
      mesh.positions.push_back(p.position);
      mesh.source_index.push_back(c * h.rows + r);
      intensity.push_back(p.intensity);
      if (h.has_rgb)
        for (int i = 0; i < 3; ++i) rgb[i].push_back(p.rgb[i]);
    }
    ++c;
  }
  RangeGrid grid;
  grid.cols = h.cols;
  grid.rows = h.rows;
  grid.column_major = true;
  grid.cell_vertex.resize(column_major.size());
  for (uint32_t col = 0; col < h.cols; ++col)
    for (uint32_t row = 0; row < h.rows; ++row)
      grid.cell_vertex[size_t(row) * h.cols + col] = column_major[size_t(col) * h.rows + row];
  mesh.grid = std::move(grid);

  auto& a = mesh.attributes;  // intensity [, red, green, blue]
  a[0].bytes.resize(intensity.size() * 4);
  if (!intensity.empty()) std::memcpy(a[0].bytes.data(), intensity.data(), a[0].bytes.size());
  if (h.has_rgb)
    for (int i = 0; i < 3; ++i) a[1 + i].bytes.assign(rgb[i].begin(), rgb[i].end());
  return mesh;
}

}  // namespace

ScanMesh ptxScanShell(const PtxScanHeader& h, const std::string& path) {
  ScanMesh mesh;
  mesh.file = h.index_in_file == 0 ? path : path + "#" + std::to_string(h.index_in_file);
  mesh.position_type = {ScalarType::kFloat64, ScalarType::kFloat64, ScalarType::kFloat64};
  mesh.sensor.kind = SensorKind::kViewpoint;
  mesh.sensor.position = h.scanner;
  auto column = [&](const char* name, ScalarType type) {
    AttributeColumn a;
    a.name = name;
    a.type = type;
    mesh.attributes.push_back(std::move(a));
  };
  column("intensity", ScalarType::kFloat32);
  if (h.has_rgb) {
    column("red", ScalarType::kUInt8);
    column("green", ScalarType::kUInt8);
    column("blue", ScalarType::kUInt8);
  }
  return mesh;
}

PtxScanHeader rigidPtxHeader(uint32_t cols, uint32_t rows, const double (&r)[3][3],
                             const Vec3& scanner) {
  PtxScanHeader h;
  h.cols = cols;
  h.rows = rows;
  h.scanner = scanner;
  for (int i = 0; i < 3; ++i) {
    h.axes[i] = {r[i][0], r[i][1], r[i][2]};
    for (int j = 0; j < 3; ++j) h.transform[i][j] = r[i][j];
  }
  h.transform[3][0] = scanner.x;
  h.transform[3][1] = scanner.y;
  h.transform[3][2] = scanner.z;
  h.transform[3][3] = 1;
  return h;
}

Result<std::unique_ptr<PtxReader>> PtxReader::open(const std::string& path) {
  return open(path, PtxReadOptions{});
}

Result<std::unique_ptr<PtxReader>> PtxReader::open(const std::string& path,
                                                   const PtxReadOptions& options) {
  auto reader = std::make_unique<PtxFileReader>();
  MESHFUSE_RETURN_IF_ERROR(reader->open(path, options));
  return std::unique_ptr<PtxReader>(std::move(reader));
}

Result<std::unique_ptr<PtxWriter>> PtxWriter::create(const std::string& path, bool rgb) {
  PtxWriteOptions options;
  options.rgb = rgb;
  return create(path, options);
}

Result<std::unique_ptr<PtxWriter>> PtxWriter::create(const std::string& path,
                                                     const PtxWriteOptions& options) {
  if (options.fixed_decimals && (*options.fixed_decimals < PtxWriteOptions::kMinFixedDecimals ||
                                 *options.fixed_decimals > PtxWriteOptions::kMaxFixedDecimals))
    return Status::invalid(path + ": fixed_decimals " + std::to_string(*options.fixed_decimals) +
                           " outside " + std::to_string(PtxWriteOptions::kMinFixedDecimals) + ".." +
                           std::to_string(PtxWriteOptions::kMaxFixedDecimals));
  std::string tmp;
  FILE* f = nullptr;
  MESHFUSE_RETURN_IF_ERROR(openTemporary(path, tmp, f));  // unbuffered: the writer buffers
  return std::unique_ptr<PtxWriter>(std::make_unique<PtxFileWriter>(path, tmp, f, options));
}

Result<std::vector<ScanMesh>> readPtxScans(const std::string& path) {
  auto opened = PtxReader::open(path);
  if (!opened.isOk()) return opened.status();
  PtxReader& reader = *opened.value();
  std::error_code ec;
  const uint64_t file_size = std::filesystem::file_size(path, ec);
  std::vector<ScanMesh> scans;
  PtxScanHeader header;
  std::vector<PtxPoint> column;
  while (true) {
    Result<bool> more = reader.nextScan(header);
    if (!more.isOk()) return more.status();
    if (!*more) break;
    const uint64_t left = ec || file_size < reader.bytesRead() ? 0 : file_size - reader.bytesRead();
    Result<ScanMesh> scan = readScanMesh(reader, header, path, left / 8, column);
    if (!scan.isOk()) return scan.status();
    scans.push_back(std::move(scan).value());
  }
  return scans;
}

}  // namespace meshfuse
