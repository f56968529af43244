// The `.scene.json` format: the scene description field by field (see scene_description.h),
// plus "surfaces", the names of the surface indices that intersect() and distance() report
// (written for readers such as eval scripts; fromJson derives them again). nlohmann's writer
// prints every double with round-trip precision, so a file read back gives the same bits.
// Reading is strict: a missing, mistyped or unknown field is an error naming its path (an
// unknown field is most often a misspelt one whose default would silently be used instead).
#include <nlohmann/json.hpp>
#include <set>

#include "meshfuse/scene/scene.h"

namespace meshfuse {

namespace {

using Json = nlohmann::ordered_json;

constexpr const char* kFormat = "meshfuse-scene";
constexpr int kVersion = 1;

// A JSON object being read: every field taken is remembered, so the rest can be reported.
class ObjectReader {
 public:
  ObjectReader(const Json& j, std::string path) : j_(j), path_(std::move(path)) {}

  static Status expectObject(const Json& j, const std::string& path) {
    if (!j.is_object()) return Status::invalid(path + ": must be an object");
    return Status::ok();
  }
  Status number(const char* key, double& out) {
    const Json* v = nullptr;
    MESHFUSE_RETURN_IF_ERROR(find(key, v));
    if (!v->is_number()) return Status::invalid(at(key) + ": must be a number");
    out = v->get<double>();
    return Status::ok();
  }
  Status integer(const char* key, int& out) {
    const Json* v = nullptr;
    MESHFUSE_RETURN_IF_ERROR(find(key, v));
    if (!v->is_number_integer() || v->get<int64_t>() < 0 || v->get<int64_t>() > 1000000)
      return Status::invalid(at(key) + ": must be an integer in [0, 1000000]");
    out = v->get<int>();
    return Status::ok();
  }
  Status unsignedInteger(const char* key, uint64_t& out) {
    const Json* v = nullptr;
    MESHFUSE_RETURN_IF_ERROR(find(key, v));
    if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<int64_t>() >= 0))
      return Status::invalid(at(key) + ": must be an integer >= 0");
    out = v->get<uint64_t>();
    return Status::ok();
  }
  Status wall(const char* key, WallSide& out) {
    const Json* v = nullptr;
    MESHFUSE_RETURN_IF_ERROR(find(key, v));
    if (v->is_string())
      for (int s = 0; s < 4; ++s)
        if (v->get<std::string>() == wallSideName(static_cast<WallSide>(s))) {
          out = static_cast<WallSide>(s);
          return Status::ok();
        }
    return Status::invalid(at(key) + ": must be \"south\", \"north\", \"west\" or \"east\"");
  }
  Status object(const char* key, const Json*& out) {
    MESHFUSE_RETURN_IF_ERROR(find(key, out));
    return expectObject(*out, at(key));
  }
  Status array(const char* key, const Json*& out) {
    MESHFUSE_RETURN_IF_ERROR(find(key, out));
    if (!out->is_array()) return Status::invalid(at(key) + ": must be an array");
    return Status::ok();
  }
  bool has(const char* key) const { return j_.contains(key); }
  void skip(const char* key) { taken_.insert(key); }
  // Call after reading every field.
  Status noOthers() const {
    for (const auto& item : j_.items())
      if (!taken_.count(item.key())) return Status::invalid(at(item.key()) + ": unknown field");
    return Status::ok();
  }
  std::string at(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

 private:
  Status find(const char* key, const Json*& out) {
    taken_.insert(key);
    const auto it = j_.find(key);
    if (it == j_.end()) return Status::invalid(at(key) + ": missing");
    out = &*it;
    return Status::ok();
  }

  const Json& j_;
  std::string path_;
  std::set<std::string> taken_;
};

Json hallOptionsJson(const HallOptions& o) {
  Json j;
  j["length"] = o.length;
  j["width"] = o.width;
  j["height"] = o.height;
  j["columns_per_side"] = o.columns_per_side;
  j["column_radius"] = o.column_radius;
  j["column_wall_gap"] = o.column_wall_gap;
  j["windows_per_long_wall"] = o.windows_per_long_wall;
  j["window_width"] = o.window_width;
  j["window_height"] = o.window_height;
  j["window_sill"] = o.window_sill;
  j["window_depth"] = o.window_depth;
  j["furniture_boxes"] = o.furniture_boxes;
  j["relief_patches"] = o.relief_patches;
  j["relief_width"] = o.relief_width;
  j["relief_height"] = o.relief_height;
  j["seed"] = o.seed;
  return j;
}

Status readHallOptions(const Json& j, const std::string& path, HallOptions& o) {
  MESHFUSE_RETURN_IF_ERROR(ObjectReader::expectObject(j, path));
  ObjectReader r(j, path);
  MESHFUSE_RETURN_IF_ERROR(r.number("length", o.length));
  MESHFUSE_RETURN_IF_ERROR(r.number("width", o.width));
  MESHFUSE_RETURN_IF_ERROR(r.number("height", o.height));
  MESHFUSE_RETURN_IF_ERROR(r.integer("columns_per_side", o.columns_per_side));
  MESHFUSE_RETURN_IF_ERROR(r.number("column_radius", o.column_radius));
  MESHFUSE_RETURN_IF_ERROR(r.number("column_wall_gap", o.column_wall_gap));
  MESHFUSE_RETURN_IF_ERROR(r.integer("windows_per_long_wall", o.windows_per_long_wall));
  MESHFUSE_RETURN_IF_ERROR(r.number("window_width", o.window_width));
  MESHFUSE_RETURN_IF_ERROR(r.number("window_height", o.window_height));
  MESHFUSE_RETURN_IF_ERROR(r.number("window_sill", o.window_sill));
  MESHFUSE_RETURN_IF_ERROR(r.number("window_depth", o.window_depth));
  MESHFUSE_RETURN_IF_ERROR(r.integer("furniture_boxes", o.furniture_boxes));
  MESHFUSE_RETURN_IF_ERROR(r.integer("relief_patches", o.relief_patches));
  MESHFUSE_RETURN_IF_ERROR(r.number("relief_width", o.relief_width));
  MESHFUSE_RETURN_IF_ERROR(r.number("relief_height", o.relief_height));
  MESHFUSE_RETURN_IF_ERROR(r.unsignedInteger("seed", o.seed));
  return r.noOthers();
}

Status readDescription(const Json& top, SceneDescription& s) {
  MESHFUSE_RETURN_IF_ERROR(ObjectReader::expectObject(top, "the document"));
  ObjectReader r(top, "");
  {
    const Json* f = nullptr;
    if (!top.contains("format")) return Status::invalid("format: missing (not a scene file?)");
    r.skip("format");
    f = &top.at("format");
    if (!f->is_string() || f->get<std::string>() != kFormat)
      return Status::invalid(std::string("format: must be \"") + kFormat + "\"");
    double version = 0;
    MESHFUSE_RETURN_IF_ERROR(r.number("version", version));
    if (version != kVersion)
      return Status::invalid("version: " + top.at("version").dump() + " is not supported (this " +
                             "build reads version " + std::to_string(kVersion) + ")");
  }
  r.skip("units");
  r.skip("surfaces");
  // The stations that scanned the scene (scansim writes them, eval reads them to tell overlap
  // from single coverage); not part of the geometry.
  r.skip("stations");
  if (r.has("generator")) {
    const Json* g = nullptr;
    MESHFUSE_RETURN_IF_ERROR(r.object("generator", g));
    ObjectReader gr(*g, "generator");
    const Json* hall = nullptr;
    MESHFUSE_RETURN_IF_ERROR(gr.object("hall", hall));
    HallOptions o;
    MESHFUSE_RETURN_IF_ERROR(readHallOptions(*hall, "generator.hall", o));
    MESHFUSE_RETURN_IF_ERROR(gr.noOthers());
    s.generator = o;
  }

  const Json* room = nullptr;
  MESHFUSE_RETURN_IF_ERROR(r.object("room", room));
  {
    ObjectReader rr(*room, "room");
    RoomDescription& d = s.room;
    MESHFUSE_RETURN_IF_ERROR(rr.number("length", d.length));
    MESHFUSE_RETURN_IF_ERROR(rr.number("width", d.width));
    MESHFUSE_RETURN_IF_ERROR(rr.number("height", d.height));
    MESHFUSE_RETURN_IF_ERROR(rr.number("floor_reflectance", d.floor_reflectance));
    MESHFUSE_RETURN_IF_ERROR(rr.number("ceiling_reflectance", d.ceiling_reflectance));
    const Json* walls = nullptr;
    MESHFUSE_RETURN_IF_ERROR(rr.object("wall_reflectance", walls));
    ObjectReader wr(*walls, "room.wall_reflectance");
    for (int w = 0; w < 4; ++w)
      MESHFUSE_RETURN_IF_ERROR(
          wr.number(wallSideName(static_cast<WallSide>(w)), d.wall_reflectance[w]));
    MESHFUSE_RETURN_IF_ERROR(wr.noOthers());
    MESHFUSE_RETURN_IF_ERROR(rr.noOthers());
  }

  // Each list: an array of objects, each read by `one`.
  const auto read_list = [&](const char* key, auto&& one) -> Status {
    const Json* arr = nullptr;
    MESHFUSE_RETURN_IF_ERROR(r.array(key, arr));
    for (size_t i = 0; i < arr->size(); ++i) {
      const std::string path = std::string(key) + "[" + std::to_string(i) + "]";
      MESHFUSE_RETURN_IF_ERROR(ObjectReader::expectObject((*arr)[i], path));
      ObjectReader er((*arr)[i], path);
      MESHFUSE_RETURN_IF_ERROR(one(er));
      MESHFUSE_RETURN_IF_ERROR(er.noOthers());
    }
    return Status::ok();
  };
  const auto read_window = [&](ObjectReader& e) -> Status {
    WindowDescription w;
    MESHFUSE_RETURN_IF_ERROR(e.wall("wall", w.wall));
    MESHFUSE_RETURN_IF_ERROR(e.number("u0", w.u0));
    MESHFUSE_RETURN_IF_ERROR(e.number("u1", w.u1));
    MESHFUSE_RETURN_IF_ERROR(e.number("v0", w.v0));
    MESHFUSE_RETURN_IF_ERROR(e.number("v1", w.v1));
    MESHFUSE_RETURN_IF_ERROR(e.number("depth", w.depth));
    MESHFUSE_RETURN_IF_ERROR(e.number("side_reflectance", w.side_reflectance));
    MESHFUSE_RETURN_IF_ERROR(e.number("back_reflectance", w.back_reflectance));
    s.windows.push_back(w);
    return Status::ok();
  };
  MESHFUSE_RETURN_IF_ERROR(read_list("windows", read_window));
  const auto read_column = [&](ObjectReader& e) -> Status {
    ColumnDescription c;
    MESHFUSE_RETURN_IF_ERROR(e.number("x", c.x));
    MESHFUSE_RETURN_IF_ERROR(e.number("y", c.y));
    MESHFUSE_RETURN_IF_ERROR(e.number("radius", c.radius));
    MESHFUSE_RETURN_IF_ERROR(e.number("reflectance", c.reflectance));
    s.columns.push_back(c);
    return Status::ok();
  };
  MESHFUSE_RETURN_IF_ERROR(read_list("columns", read_column));
  const auto read_box = [&](ObjectReader& e) -> Status {
    BoxDescription b;
    MESHFUSE_RETURN_IF_ERROR(e.number("x", b.x));
    MESHFUSE_RETURN_IF_ERROR(e.number("y", b.y));
    MESHFUSE_RETURN_IF_ERROR(e.number("half_x", b.half_x));
    MESHFUSE_RETURN_IF_ERROR(e.number("half_y", b.half_y));
    MESHFUSE_RETURN_IF_ERROR(e.number("height", b.height));
    MESHFUSE_RETURN_IF_ERROR(e.number("yaw_deg", b.yaw_deg));
    MESHFUSE_RETURN_IF_ERROR(e.number("reflectance", b.reflectance));
    s.boxes.push_back(b);
    return Status::ok();
  };
  MESHFUSE_RETURN_IF_ERROR(read_list("boxes", read_box));
  const auto read_relief = [&](ObjectReader& e) -> Status {
    ReliefDescription d;
    MESHFUSE_RETURN_IF_ERROR(e.wall("wall", d.wall));
    MESHFUSE_RETURN_IF_ERROR(e.number("u0", d.u0));
    MESHFUSE_RETURN_IF_ERROR(e.number("u1", d.u1));
    MESHFUSE_RETURN_IF_ERROR(e.number("v0", d.v0));
    MESHFUSE_RETURN_IF_ERROR(e.number("v1", d.v1));
    MESHFUSE_RETURN_IF_ERROR(e.number("margin", d.margin));
    MESHFUSE_RETURN_IF_ERROR(e.number("reflectance", d.reflectance));
    const Json* waves = nullptr;
    MESHFUSE_RETURN_IF_ERROR(e.array("waves", waves));
    for (size_t k = 0; k < waves->size(); ++k) {
      const std::string path = e.at("waves") + "[" + std::to_string(k) + "]";
      MESHFUSE_RETURN_IF_ERROR(ObjectReader::expectObject((*waves)[k], path));
      ObjectReader wr((*waves)[k], path);
      ReliefWave w;
      MESHFUSE_RETURN_IF_ERROR(wr.number("amplitude", w.amplitude));
      MESHFUSE_RETURN_IF_ERROR(wr.number("ku", w.ku));
      MESHFUSE_RETURN_IF_ERROR(wr.number("kv", w.kv));
      MESHFUSE_RETURN_IF_ERROR(wr.number("phase", w.phase));
      MESHFUSE_RETURN_IF_ERROR(wr.noOthers());
      d.waves.push_back(w);
    }
    s.reliefs.push_back(std::move(d));
    return Status::ok();
  };
  MESHFUSE_RETURN_IF_ERROR(read_list("reliefs", read_relief));
  return r.noOthers();
}

}  // namespace

std::string Scene::toJson() const {
  const SceneDescription& s = description();
  Json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["units"] =
      "metres; yaw_deg in degrees; wave numbers ku, kv in radians per metre, phases in radians";
  if (s.generator) j["generator"]["hall"] = hallOptionsJson(*s.generator);
  Json names = Json::array();
  for (uint32_t i = 0; i < surfaceCount(); ++i) names.push_back(surfaceName(i));
  j["surfaces"] = names;
  Json& room = j["room"];
  room["length"] = s.room.length;
  room["width"] = s.room.width;
  room["height"] = s.room.height;
  room["floor_reflectance"] = s.room.floor_reflectance;
  room["ceiling_reflectance"] = s.room.ceiling_reflectance;
  for (int w = 0; w < 4; ++w)
    room["wall_reflectance"][wallSideName(static_cast<WallSide>(w))] = s.room.wall_reflectance[w];
  j["windows"] = Json::array();
  for (const auto& w : s.windows)
    j["windows"].push_back({{"wall", wallSideName(w.wall)},
                            {"u0", w.u0},
                            {"u1", w.u1},
                            {"v0", w.v0},
                            {"v1", w.v1},
                            {"depth", w.depth},
                            {"side_reflectance", w.side_reflectance},
                            {"back_reflectance", w.back_reflectance}});
  j["columns"] = Json::array();
  for (const auto& c : s.columns)
    j["columns"].push_back(
        {{"x", c.x}, {"y", c.y}, {"radius", c.radius}, {"reflectance", c.reflectance}});
  j["boxes"] = Json::array();
  for (const auto& b : s.boxes)
    j["boxes"].push_back({{"x", b.x},
                          {"y", b.y},
                          {"half_x", b.half_x},
                          {"half_y", b.half_y},
                          {"height", b.height},
                          {"yaw_deg", b.yaw_deg},
                          {"reflectance", b.reflectance}});
  j["reliefs"] = Json::array();
  for (const auto& r : s.reliefs) {
    Json waves = Json::array();
    for (const auto& w : r.waves)
      waves.push_back({{"amplitude", w.amplitude}, {"ku", w.ku}, {"kv", w.kv}, {"phase", w.phase}});
    j["reliefs"].push_back({{"wall", wallSideName(r.wall)},
                            {"u0", r.u0},
                            {"u1", r.u1},
                            {"v0", r.v0},
                            {"v1", r.v1},
                            {"margin", r.margin},
                            {"reflectance", r.reflectance},
                            {"waves", waves}});
  }
  return j.dump(2) + "\n";
}

Result<Scene> Scene::fromJson(const std::string& text, const std::string& name_for_errors) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.what() reads "[json.exception.parse_error.101] parse error at line 3, column 5: ...".
    std::string what = e.what();
    const auto pos = what.find("] ");
    if (pos != std::string::npos) what = what.substr(pos + 2);
    return Status::invalid(name_for_errors + ": not valid JSON: " + what);
  }
  SceneDescription s;
  const Status st = readDescription(j, s);
  if (!st.isOk()) return st.withContext(name_for_errors);
  auto scene = build(s);
  if (!scene.isOk()) return scene.status().withContext(name_for_errors);
  return scene;
}

}  // namespace meshfuse
