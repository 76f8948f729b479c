#include "openmocap/capture/camera_rig.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <sstream>

#include "openmocap/body/body.hpp"
#include "openmocap/core/assets.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/json.hpp"

namespace omc {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string fmt_num(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

/// splitmix64: a fixed, portable generator (std distributions differ
/// between standard libraries).
struct Rng {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int integer(int a, int b) { return a + int(next() % std::uint64_t(b - a + 1)); }
};

Vec3 json_vec3(const Json& j, const std::string& key, const std::string& file, const std::string& ctx) {
  auto v = json_get<std::vector<double>>(j, key, file, ctx);
  if (v.size() != 3) throw_json_error(file, "key '" + key + "' in " + ctx + " must have 3 numbers");
  return {v[0], v[1], v[2]};
}

Json vec_json(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }

/// Möller–Trumbore in double, both faces; t > 0 only.
bool ray_hits_triangle(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 e1 = b - a, e2 = c - a;
  const Vec3 p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-15) return false;
  const double inv = 1.0 / det;
  const Vec3 s = o - a;
  const double u = s.dot(p) * inv;
  if (u < 0 || u > 1) return false;
  const Vec3 q = s.cross(e1);
  const double v = d.dot(q) * inv;
  if (v < 0 || u + v > 1) return false;
  return e2.dot(q) * inv > 0;
}

/// Point inside a closed mesh: majority vote of the crossing parity of three
/// rays in skew directions (robust against a ray through an edge).
bool inside_mesh(const Vec3& p, const BodyInstance& body) {
  static const Vec3 dirs[3] = {Vec3(1, 0.1234, 0.0571).normalized(), Vec3(-0.0731, 1, 0.2113).normalized(),
                               Vec3(0.1571, -0.0917, 1).normalized()};
  int votes = 0;
  for (const Vec3& d : dirs) {
    int crossings = 0;
    for (const auto& t : body.triangles)
      crossings += ray_hits_triangle(p, d, body.rest_vertices[t[0]].cast<double>(),
                                     body.rest_vertices[t[1]].cast<double>(),
                                     body.rest_vertices[t[2]].cast<double>());
    votes += crossings & 1;
  }
  return votes >= 2;
}

Camera parse_camera(const Json& j, const Json& defaults, int index, const std::string& file) {
  Camera cam;
  const std::string ctx = "camera " + std::to_string(index);
  if (!j.is_object()) throw_json_error(file, ctx + " is not an object");
  cam.name = j.contains("name") ? json_get<std::string>(j, "name", file, ctx) : "cam" + std::to_string(index + 1);
  const std::string cctx = "camera '" + cam.name + "'";
  auto number = [&](const char* key, double fallback) {
    if (j.contains(key)) return json_get<double>(j, key, file, cctx);
    if (defaults.is_object() && defaults.contains(key)) return json_get<double>(defaults, key, file, "defaults");
    return fallback;
  };
  cam.position = json_vec3(j, "position", file, cctx);
  cam.hfov_deg = number("hfov_deg", cam.hfov_deg);
  cam.vfov_deg = number("vfov_deg", cam.vfov_deg);
  cam.near_m = number("near_m", cam.near_m);
  cam.far_m = number("far_m", cam.far_m);
  const int ways = int(j.contains("look_at")) + int(j.contains("orientation")) + int(j.contains("quaternion"));
  if (ways != 1)
    throw_json_error(file, cctx + " needs exactly one of 'look_at', 'orientation' or 'quaternion'");
  if (j.contains("look_at")) {
    Vec3 up = j.contains("up") ? json_vec3(j, "up", file, cctx) : Vec3::UnitZ();
    try {
      Camera aimed = Camera::look_at(cam.name, cam.position, json_vec3(j, "look_at", file, cctx), up);
      cam.orientation = aimed.orientation;
    } catch (const Error& e) {
      throw_json_error(file, e.message());
    }
  } else if (j.contains("orientation")) {
    auto rows = json_get<std::vector<std::vector<double>>>(j, "orientation", file, cctx);
    if (rows.size() != 3 || rows[0].size() != 3 || rows[1].size() != 3 || rows[2].size() != 3)
      throw_json_error(file, "key 'orientation' in " + cctx + " must be 3 rows of 3 numbers");
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) cam.orientation(r, c) = rows[r][c];
  } else {
    auto q = json_get<std::vector<double>>(j, "quaternion", file, cctx);
    if (q.size() != 4) throw_json_error(file, "key 'quaternion' in " + cctx + " must be [w, x, y, z]");
    Quat quat(q[0], q[1], q[2], q[3]);
    if (quat.norm() < 1e-9) throw_json_error(file, "key 'quaternion' in " + cctx + " has zero length");
    cam.orientation = quat.normalized().toRotationMatrix();
  }
  try {
    cam.check();
  } catch (const Error& e) {
    throw_json_error(file, e.message());
  }
  return cam;
}

}  // namespace

bool Camera::sees(const Vec3& p) const {
  const Vec3 d = p - position;
  const double r = d.norm();
  if (r < near_m || r > far_m) return false;
  const Vec3 c = orientation.transpose() * d;
  if (c.z() <= 0) return false;
  return std::abs(c.x()) <= std::tan(0.5 * hfov_deg * kDeg) * c.z() &&
         std::abs(c.y()) <= std::tan(0.5 * vfov_deg * kDeg) * c.z();
}

Camera Camera::look_at(std::string name, const Vec3& position, const Vec3& target, const Vec3& up) {
  const Vec3 f = target - position;
  if (f.norm() < 1e-9) throw Error("camera '" + name + "': look_at equals the position");
  const Vec3 fwd = f.normalized();
  Vec3 right = fwd.cross(up);
  if (right.norm() < 1e-9 * std::max(1.0, up.norm()))
    throw Error("camera '" + name + "': the view direction is parallel to 'up'");
  right.normalize();
  const Vec3 down = fwd.cross(right);
  Camera c;
  c.name = std::move(name);
  c.position = position;
  c.orientation.col(0) = right;
  c.orientation.col(1) = down;
  c.orientation.col(2) = fwd;
  return c;
}

void Camera::check() const {
  const std::string who = "camera '" + name + "'";
  if (!position.allFinite()) throw Error(who + ": position is not finite");
  if (!orientation.allFinite() || (orientation.transpose() * orientation - Mat3::Identity()).norm() > 1e-6 ||
      orientation.determinant() < 0)
    throw Error(who + ": orientation is not a rotation (orthonormal, determinant +1)");
  if (!(hfov_deg > 0 && hfov_deg < 180)) throw Error(who + ": hfov_deg " + fmt_num(hfov_deg) + " not in (0, 180)");
  if (!(vfov_deg > 0 && vfov_deg < 180)) throw Error(who + ": vfov_deg " + fmt_num(vfov_deg) + " not in (0, 180)");
  if (!(near_m >= 0)) throw Error(who + ": near_m must be >= 0");
  if (!(far_m > near_m)) throw Error(who + ": far_m must be greater than near_m");
}

CameraRig::CameraRig(std::vector<Camera> cameras, std::string name, CaptureVolume volume)
    : name_(std::move(name)), volume_(volume), cameras_(std::move(cameras)) {
  if (!(volume_.max.array() > volume_.min.array()).all())
    throw Error("camera rig '" + name_ + "': the capture volume's max must exceed its min");
  views_.reserve(cameras_.size());
  for (Camera& c : cameras_) {
    c.check();
    // Re-orthonormalise so that float views are exact rotations.
    Eigen::JacobiSVD<Mat3> svd(c.orientation, Eigen::ComputeFullU | Eigen::ComputeFullV);
    c.orientation = svd.matrixU() * svd.matrixV().transpose();
    CameraView v;
    v.position = c.position.cast<float>();
    v.world_to_camera = c.orientation.transpose().cast<float>();
    v.tan_half_h = float(std::tan(0.5 * c.hfov_deg * kDeg));
    v.tan_half_v = float(std::tan(0.5 * c.vfov_deg * kDeg));
    v.near2 = float(c.near_m * c.near_m);
    v.far2 = float(c.far_m * c.far_m);
    views_.push_back(v);
  }
}

namespace {
CameraRig rig_from_json(const Json& j, const std::string& file) {
  if (!j.is_object()) throw_json_error(file, "a camera rig must be a JSON object");
  const std::string name = j.contains("name") ? json_get<std::string>(j, "name", file) : std::string();
  CaptureVolume vol;
  if (j.contains("volume")) {
    const Json& v = j["volume"];
    vol.min = json_vec3(v, "min", file, "volume");
    vol.max = json_vec3(v, "max", file, "volume");
    if (!(vol.max.array() > vol.min.array()).all())
      throw_json_error(file, "volume: every 'max' coordinate must exceed 'min'");
  }
  const Json defaults = j.contains("defaults") ? j["defaults"] : Json::object();
  if (!j.contains("cameras") || !j["cameras"].is_array()) throw_json_error(file, "missing array 'cameras'");
  std::vector<Camera> cams;
  int i = 0;
  for (const Json& c : j["cameras"]) cams.push_back(parse_camera(c, defaults, i++, file));
  if (cams.empty()) throw_json_error(file, "'cameras' is empty");
  return CameraRig(std::move(cams), name, vol);
}
}  // namespace

CameraRig CameraRig::from_json_text(const std::string& text, const std::string& file) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const Json::parse_error& e) {
    throw Error::at_offset(file, e.byte > 0 ? static_cast<std::int64_t>(e.byte) - 1 : 0,
                           std::string("malformed JSON: ") + e.what());
  }
  return rig_from_json(j, file);
}

CameraRig CameraRig::load(const std::filesystem::path& path) { return rig_from_json(load_json(path), path.string()); }

std::vector<std::string> CameraRig::preset_names() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(assets_dir() / "rigs", ec))
    if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

CameraRig CameraRig::preset(const std::string& name_or_path) {
  const auto file = assets_dir() / "rigs" / (name_or_path + ".json");
  if (std::filesystem::exists(file)) return load(file);
  if (std::filesystem::exists(name_or_path)) return load(name_or_path);
  std::string list;
  for (const auto& n : preset_names()) list += (list.empty() ? "" : ", ") + n;
  throw Error("unknown camera rig '" + name_or_path + "' (presets: " + list + "; or a path to a rig JSON file)");
}

CameraRig CameraRig::ring(int n, double radius_m, double low_m, double high_m, double target_z_m,
                          const Camera& lens) {
  if (n < 1) throw Error("ring rig: need at least one camera");
  std::vector<Camera> cams;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * i / n;
    const double h = (i % 2 == 0) ? low_m : high_m;
    char name[16];
    std::snprintf(name, sizeof name, "cam%02d", i + 1);
    Camera c = Camera::look_at(name, Vec3(radius_m * std::cos(a), radius_m * std::sin(a), h),
                               Vec3(0, 0, target_z_m));
    c.hfov_deg = lens.hfov_deg, c.vfov_deg = lens.vfov_deg, c.near_m = lens.near_m, c.far_m = lens.far_m;
    cams.push_back(std::move(c));
  }
  return CameraRig(std::move(cams), "ring" + std::to_string(n));
}

CameraRig CameraRig::random(const RandomRigOptions& o, std::uint64_t seed) {
  if (o.min_cameras < 1 || o.max_cameras < o.min_cameras) throw Error("random rig: bad camera count range");
  if (o.radius_min_m <= 0 || o.radius_max_m < o.radius_min_m) throw Error("random rig: bad radius range");
  if (o.height_max_m < o.height_min_m) throw Error("random rig: bad height range");
  if (o.hfov_min_deg <= 0 || o.hfov_max_deg >= 180 || o.hfov_max_deg < o.hfov_min_deg)
    throw Error("random rig: bad hfov range");
  if (o.aspect_min <= 0 || o.aspect_max < o.aspect_min) throw Error("random rig: bad aspect range");
  if (o.far_min_m <= o.near_m || o.far_max_m < o.far_min_m) throw Error("random rig: bad range (near/far)");
  Rng rng{seed ^ 0x6F6D632D72696721ull};
  const int n = rng.integer(o.min_cameras, o.max_cameras);
  const double phase = rng.uniform(0, 2 * std::numbers::pi);
  std::vector<Camera> cams;
  const Vec3 centre = o.volume.center();
  for (int i = 0; i < n; ++i) {
    const double a = phase + 2 * std::numbers::pi * i / n +
                     rng.uniform(-o.azimuth_jitter_deg, o.azimuth_jitter_deg) * kDeg;
    const double r = rng.uniform(o.radius_min_m, o.radius_max_m);
    const double h = rng.uniform(o.height_min_m, o.height_max_m);
    const Vec3 target(rng.uniform(o.target_min.x(), o.target_max.x()), rng.uniform(o.target_min.y(), o.target_max.y()),
                      rng.uniform(o.target_min.z(), o.target_max.z()));
    char name[16];
    std::snprintf(name, sizeof name, "cam%02d", i + 1);
    const Vec3 pos(centre.x() + r * std::cos(a), centre.y() + r * std::sin(a), h);
    Camera c = Camera::look_at(name, pos, target);
    c.hfov_deg = rng.uniform(o.hfov_min_deg, o.hfov_max_deg);
    const double aspect = rng.uniform(o.aspect_min, o.aspect_max);
    c.vfov_deg = 2 * std::atan(std::tan(0.5 * c.hfov_deg * kDeg) / aspect) / kDeg;
    c.near_m = o.near_m;
    c.far_m = rng.uniform(o.far_min_m, o.far_max_m);
    cams.push_back(std::move(c));
  }
  return CameraRig(std::move(cams), "random-" + std::to_string(seed), o.volume);
}

std::string CameraRig::to_json_text() const {
  Json j;
  j["format"] = "openmocap-rig";
  j["version"] = 1;
  j["name"] = name_;
  j["volume"] = {{"min", vec_json(volume_.min)}, {"max", vec_json(volume_.max)}};
  Json cams = Json::array();
  for (const Camera& c : cameras_) {
    Json o = Json::array();
    for (int r = 0; r < 3; ++r) o.push_back(Json::array({c.orientation(r, 0), c.orientation(r, 1), c.orientation(r, 2)}));
    cams.push_back({{"name", c.name},
                    {"position", vec_json(c.position)},
                    {"orientation", o},
                    {"hfov_deg", c.hfov_deg},
                    {"vfov_deg", c.vfov_deg},
                    {"near_m", c.near_m},
                    {"far_m", c.far_m}});
  }
  j["cameras"] = cams;
  return j.dump(2) + "\n";
}

void CameraRig::save(const std::filesystem::path& path) const { write_file_atomic(path, to_json_text()); }

std::vector<std::string> CameraRig::validate(const BodyInstance* body) const {
  std::vector<std::string> w;
  if (cameras_.size() < 2)
    w.push_back("rig '" + name_ + "' has " + std::to_string(cameras_.size()) +
                " camera(s): no marker can be triangulated by 2 cameras");
  std::set<std::string> names;
  // A 7 x 7 x 5 grid over the capture volume.
  std::vector<Vec3> grid;
  for (int i = 0; i < 7; ++i)
    for (int k = 0; k < 7; ++k)
      for (int l = 0; l < 5; ++l)
        grid.push_back(volume_.min + Vec3(i / 6.0, k / 6.0, l / 4.0).cwiseProduct(volume_.max - volume_.min));
  const Vec3 centre = volume_.center();
  for (const Camera& c : cameras_) {
    const std::string who = "camera '" + c.name + "'";
    if (!names.insert(c.name).second) w.push_back(who + ": duplicate name");
    if (c.position.z() < 0) w.push_back(who + " is below the floor (z = " + fmt_num(c.position.z()) + " m)");
    const int seen = int(std::count_if(grid.begin(), grid.end(), [&](const Vec3& p) { return c.sees(p); }));
    if (seen == 0)
      w.push_back(who + " sees no point of the capture volume: it looks away from it or the volume is out of "
                        "its range [" + fmt_num(c.near_m) + ", " + fmt_num(c.far_m) + "] m");
    else if (c.forward().dot(centre - c.position) <= 0)
      w.push_back(who + " faces away from the centre of the capture volume");
    if (body && body->triangle_count() > 0 && inside_mesh(c.position, *body))
      w.push_back(who + " is inside the body (rest pose) at (" + fmt_num(c.position.x()) + ", " +
                  fmt_num(c.position.y()) + ", " + fmt_num(c.position.z()) + ")");
  }
  return w;
}

}  // namespace omc
