// The scalar types a PLY property can have. meshfuse remembers each input column's type so an
// output vertex is written with the very bits it was read with (DESIGN invariant 1).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string_view>

namespace meshfuse {

enum class ScalarType : uint8_t {
  kInt8,
  kUInt8,
  kInt16,
  kUInt16,
  kInt32,
  kUInt32,
  kFloat32,
  kFloat64
};

constexpr size_t scalarSize(ScalarType t) {
  switch (t) {
    case ScalarType::kInt8:
    case ScalarType::kUInt8:
      return 1;
    case ScalarType::kInt16:
    case ScalarType::kUInt16:
      return 2;
    case ScalarType::kInt32:
    case ScalarType::kUInt32:
    case ScalarType::kFloat32:
      return 4;
    case ScalarType::kFloat64:
      return 8;
  }
  return 0;
}

constexpr bool isFloating(ScalarType t) {
  return t == ScalarType::kFloat32 || t == ScalarType::kFloat64;
}

// PLY spelling, the one meshfuse writes: char uchar short ushort int uint float double.
std::string_view plyTypeName(ScalarType t);
// Accepts both PLY spellings (e.g. "float" and "float32", "uchar" and "uint8").
std::optional<ScalarType> parsePlyType(std::string_view name);

// Every value of every PLY type is exactly representable as a double.
double scalarToDouble(ScalarType t, const unsigned char* bytes);
// Writes v (assumed representable) as type t, native byte order.
void doubleToScalar(ScalarType t, double v, unsigned char* bytes);

// The narrowest type that holds every value of both a and b exactly (for columns that two
// inputs store with different types).
ScalarType widerType(ScalarType a, ScalarType b);

}  // namespace meshfuse
