#include "meshfuse/mesh/scalar_type.h"

namespace meshfuse {

std::string_view plyTypeName(ScalarType t) {
  switch (t) {
    case ScalarType::kInt8:
      return "char";
    case ScalarType::kUInt8:
      return "uchar";
    case ScalarType::kInt16:
      return "short";
    case ScalarType::kUInt16:
      return "ushort";
    case ScalarType::kInt32:
      return "int";
    case ScalarType::kUInt32:
      return "uint";
    case ScalarType::kFloat32:
      return "float";
    case ScalarType::kFloat64:
      return "double";
  }
  return "?";
}

std::optional<ScalarType> parsePlyType(std::string_view n) {
  if (n == "char" || n == "int8") return ScalarType::kInt8;
  if (n == "uchar" || n == "uint8") return ScalarType::kUInt8;
  if (n == "short" || n == "int16") return ScalarType::kInt16;
  if (n == "ushort" || n == "uint16") return ScalarType::kUInt16;
  if (n == "int" || n == "int32") return ScalarType::kInt32;
  if (n == "uint" || n == "uint32") return ScalarType::kUInt32;
  if (n == "float" || n == "float32") return ScalarType::kFloat32;
  if (n == "double" || n == "float64") return ScalarType::kFloat64;
  return std::nullopt;
}

namespace {
template <typename T>
T load(const unsigned char* b) {
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}
template <typename T>
void store(T v, unsigned char* b) {
  std::memcpy(b, &v, sizeof(T));
}
}  // namespace

double scalarToDouble(ScalarType t, const unsigned char* b) {
  switch (t) {
    case ScalarType::kInt8:
      return load<int8_t>(b);
    case ScalarType::kUInt8:
      return load<uint8_t>(b);
    case ScalarType::kInt16:
      return load<int16_t>(b);
    case ScalarType::kUInt16:
      return load<uint16_t>(b);
    case ScalarType::kInt32:
      return load<int32_t>(b);
    case ScalarType::kUInt32:
      return load<uint32_t>(b);
    case ScalarType::kFloat32:
      return load<float>(b);
    case ScalarType::kFloat64:
      return load<double>(b);
  }
  return 0;
}

void doubleToScalar(ScalarType t, double v, unsigned char* b) {
  switch (t) {
    case ScalarType::kInt8:
      store(static_cast<int8_t>(v), b);
      break;
    case ScalarType::kUInt8:
      store(static_cast<uint8_t>(v), b);
      break;
    case ScalarType::kInt16:
      store(static_cast<int16_t>(v), b);
      break;
    case ScalarType::kUInt16:
      store(static_cast<uint16_t>(v), b);
      break;
    case ScalarType::kInt32:
      store(static_cast<int32_t>(v), b);
      break;
    case ScalarType::kUInt32:
      store(static_cast<uint32_t>(v), b);
      break;
    case ScalarType::kFloat32:
      store(static_cast<float>(v), b);
      break;
    case ScalarType::kFloat64:
      store(v, b);
      break;
  }
}

ScalarType widerType(ScalarType a, ScalarType b) {
  if (a == b) return a;
  // Any mix involving floating point, or signed with unsigned 32-bit, needs double (float holds
  // 24-bit integers only; double holds every PLY integer).
  const bool af = isFloating(a), bf = isFloating(b);
  if (af || bf) {
    if (a == ScalarType::kFloat64 || b == ScalarType::kFloat64) return ScalarType::kFloat64;
    const ScalarType other = af ? b : a;
    if (isFloating(other) || scalarSize(other) <= 2) return ScalarType::kFloat32;
    return ScalarType::kFloat64;
  }
  auto isSigned = [](ScalarType t) {
    return t == ScalarType::kInt8 || t == ScalarType::kInt16 || t == ScalarType::kInt32;
  };
  const size_t sa = scalarSize(a), sb = scalarSize(b);
  if (isSigned(a) == isSigned(b)) return sa >= sb ? a : b;
  // Signed and unsigned: a signed type strictly wider than the unsigned one.
  const size_t need = std::max(isSigned(a) ? sa : sa * 2, isSigned(b) ? sb : sb * 2);
  if (need <= 2) return ScalarType::kInt16;
  if (need <= 4) return ScalarType::kInt32;
  return ScalarType::kFloat64;
}

}  // namespace meshfuse
