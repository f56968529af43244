// Hand-made PLY bytes for the io tests: an encoder that lays out scalars in either byte order
// by shifting (independent of the reader's swapping) and the exact ascii spelling of a value.
#pragma once

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <type_traits>

#include "meshfuse/mesh/scalar_type.h"

namespace meshfuse::testing {

enum class Encoding { kAscii, kLittle, kBig };

inline const char* formatName(Encoding e) {
  switch (e) {
    case Encoding::kAscii:
      return "ascii";
    case Encoding::kLittle:
      return "binary_little_endian";
    case Encoding::kBig:
      return "binary_big_endian";
  }
  return "?";
}

// The raw bits of a scalar, zero-extended to 64 bits.
template <typename T>
uint64_t bitsOf(T v) {
  static_assert(std::is_arithmetic_v<T> && sizeof(T) <= 8);
  if constexpr (std::is_floating_point_v<T>) {
    using U = std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>;
    return std::bit_cast<U>(v);
  } else {
    return static_cast<uint64_t>(static_cast<std::make_unsigned_t<T>>(v));
  }
}

// A value as ascii PLY spells it: integers in decimal, floats with enough digits to round-trip.
template <typename T>
std::string asciiOf(T v) {
  char buf[64];
  if constexpr (std::is_same_v<T, float>) {
    std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
  } else if constexpr (std::is_same_v<T, double>) {
    std::snprintf(buf, sizeof buf, "%.17g", v);
  } else if constexpr (std::is_signed_v<T>) {
    std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(v));
  } else {
    std::snprintf(buf, sizeof buf, "%llu", static_cast<unsigned long long>(v));
  }
  return buf;
}

// Appends element data in one encoding: ascii values separated by spaces, one instance a line
// (call endLine), or binary bytes in the chosen order.
class BodyWriter {
 public:
  explicit BodyWriter(Encoding e) : enc_(e) {}

  template <typename T>
  BodyWriter& put(T v) {
    return putScalar(bitsOf(v), sizeof(T), asciiOf(v));
  }
  // One scalar given as its bits (binary) and its spelling (ascii).
  BodyWriter& putScalar(uint64_t bits, size_t size, const std::string& ascii) {
    if (enc_ == Encoding::kAscii) {
      if (!line_start_) out_ += ' ';
      out_ += ascii;
      line_start_ = false;
      return *this;
    }
    for (size_t i = 0; i < size; ++i) {
      const size_t shift = 8 * (enc_ == Encoding::kLittle ? i : size - 1 - i);
      out_ += static_cast<char>((bits >> shift) & 0xff);
    }
    return *this;
  }
  // An integer written as the PLY integer type t (the value must fit).
  BodyWriter& putInt(ScalarType t, int64_t v) {
    switch (t) {
      case ScalarType::kInt8:
        return put(static_cast<int8_t>(v));
      case ScalarType::kUInt8:
        return put(static_cast<uint8_t>(v));
      case ScalarType::kInt16:
        return put(static_cast<int16_t>(v));
      case ScalarType::kUInt16:
        return put(static_cast<uint16_t>(v));
      case ScalarType::kInt32:
        return put(static_cast<int32_t>(v));
      case ScalarType::kUInt32:
        return put(static_cast<uint32_t>(v));
      case ScalarType::kFloat32:
      case ScalarType::kFloat64:
        break;
    }
    return put(v);  // not reached by the tests: only integer types are passed
  }
  BodyWriter& endLine() {
    if (enc_ == Encoding::kAscii) out_ += '\n';
    line_start_ = true;
    return *this;
  }
  const std::string& str() const { return out_; }

 private:
  Encoding enc_;
  std::string out_;
  bool line_start_ = true;
};

}  // namespace meshfuse::testing
