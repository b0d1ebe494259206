// The Python module `touchcal` (pybind11): a thin binding over the library,
// not a second implementation. Every result comes from the same library
// calls as the command-line tools (refine-calibration, compare-calibrations,
// simulate-session), so a calibration saved from Python equals the tool's
// file. See python/README.md and docs in README.md.
//
// Images of a Session built in memory (from numpy arrays, or simulate())
// are kept as arrays; the library reads images from session.dir, so
// Session.save(dir) writes them as PNG beside session.yaml, and calibrate()
// or compare() of an in-memory session first saves it into a temporary
// folder (removed afterwards): the result, its session fingerprint
// included, is the one the tools give on the saved folder.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <random>
#include <string>
#include <system_error>
#include <vector>

#include "touchcal/calibration.h"
#include "touchcal/compare.h"
#include "touchcal/errors.h"
#include "touchcal/geometry.h"
#include "touchcal/input_checks.h"
#include "touchcal/limits.h"
#include "touchcal/methods.h"
#include "touchcal/metrics.h"
#include "touchcal/observations.h"
#include "touchcal/pipeline.h"
#include "touchcal/png_io.h"
#include "touchcal/session.h"
#include "touchcal/simulator.h"
#include "touchcal/version.h"

namespace py = pybind11;
namespace fs = std::filesystem;
using namespace touchcal;

namespace {

// ---- sessions ---------------------------------------------------------------

// A session and, when it lives in memory, its images (CV_8UC1/3 colour,
// CV_16U depth, by view; empty Mat = no depth for that view).
struct PySession {
  Session session;
  std::vector<cv::Mat> color;
  std::vector<cv::Mat> depth;
  std::optional<SimTruth> truth;  // simulate(): written as ground_truth.yaml
  bool InMemory() const { return session.dir.empty(); }
};

// An image's array: exactly the dtype T (no silent casting: -5.0 must not
// become 251), 2 or 3 dimensions as expected, not empty, within the
// session's image limits.
template <typename T>
py::array_t<T, py::array::c_style> ImageArray(const py::array& a,
                                              const std::string& what,
                                              const std::string& expected) {
  if (!a.dtype().is(py::dtype::of<T>()))
    throw InputError("(session)", what,
                     "expected " + expected + ", got dtype " +
                         std::string(py::str(a.dtype())) +
                         " (convert it explicitly, e.g. .astype(...))");
  auto c = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!c || c.ndim() < 2 || c.shape(0) == 0 || c.shape(1) == 0)
    throw InputError("(session)", what,
                     "expected " + expected + " with at least one pixel");
  const auto pixels = static_cast<uint64_t>(c.shape(0)) * c.shape(1);
  if (c.shape(0) > limits::kMaxImageSide ||
      c.shape(1) > limits::kMaxImageSide || pixels > limits::kMaxImagePixels)
    throw InputError("(session)", what,
                     "is larger than the image limits (docs/session-format.md, "
                     "\"Limits\")");
  return c;
}

cv::Mat ImageFromArray(const py::array& a, bool depth, size_t view) {
  const std::string what =
      "views[" + std::to_string(view) + "]." + (depth ? "depth" : "color");
  if (depth) {
    const std::string expected = "an HxW uint16 array (depth units)";
    auto d = ImageArray<uint16_t>(a, what, expected);
    if (d.ndim() != 2)
      throw InputError("(session)", what, "expected " + expected);
    cv::Mat m(static_cast<int>(d.shape(0)), static_cast<int>(d.shape(1)),
              CV_16U);
    std::copy(d.data(), d.data() + d.size(), m.ptr<uint16_t>());
    return m;
  }
  const std::string expected = "an HxW or HxWx3 (BGR) uint8 array";
  auto c = ImageArray<uint8_t>(a, what, expected);
  if (!(c.ndim() == 2 || (c.ndim() == 3 && c.shape(2) == 3)))
    throw InputError("(session)", what, "expected " + expected);
  cv::Mat m(static_cast<int>(c.shape(0)), static_cast<int>(c.shape(1)),
            c.ndim() == 2 ? CV_8UC1 : CV_8UC3);
  std::copy(c.data(), c.data() + c.size(), m.ptr<uint8_t>());
  return m;
}

py::array ArrayFromImage(const cv::Mat& m) {
  if (m.depth() == CV_16U) {
    py::array_t<uint16_t> a({m.rows, m.cols});
    for (int r = 0; r < m.rows; ++r)
      std::copy(m.ptr<uint16_t>(r), m.ptr<uint16_t>(r) + m.cols,
                a.mutable_data(r, 0));
    return std::move(a);
  }
  const int ch = m.channels();
  std::vector<py::ssize_t> shape = {m.rows, m.cols};
  if (ch > 1) shape.push_back(ch);
  py::array_t<uint8_t> a(shape);
  for (int r = 0; r < m.rows; ++r)
    std::copy(m.ptr<uint8_t>(r), m.ptr<uint8_t>(r) + m.cols * ch,
              a.mutable_data() + static_cast<size_t>(r) * m.cols * ch);
  return std::move(a);
}

template <typename T>
T Get(const py::dict& d, const char* key, T fallback) {
  if (!d.contains(key)) return fallback;
  try {
    return d[key].cast<T>();
  } catch (const py::cast_error&) {
    throw InputError("(session)", key,
                     "has the wrong type (" +
                         std::string(py::str(py::type::of(d[key]))) + ")");
  }
}

// An Nx3 (or a 3-vector) of finite numbers, at least min_rows rows.
Eigen::MatrixXd Rows3(const py::handle& h, const std::string& what,
                      Eigen::Index min_rows = 1) {
  Eigen::MatrixXd m;
  try {
    m = h.cast<Eigen::MatrixXd>();
  } catch (const py::cast_error&) {
    throw InputError("(session)", what,
                     "expected an Nx3 array of numbers (metres)");
  }
  if (m.cols() != 3 && m.rows() == 3 && m.cols() == 1) m.transposeInPlace();
  if (m.cols() != 3 || m.rows() < min_rows)
    throw InputError("(session)", what,
                     "expected an Nx3 array (metres) with at least " +
                         std::to_string(min_rows) + " row" +
                         (min_rows == 1 ? "" : "s") + ", got " +
                         std::to_string(m.rows()) + "x" +
                         std::to_string(m.cols()));
  if (!m.allFinite())
    throw InputError("(session)", what, "has a non-finite value");
  return m;
}

// A rigid 4x4 (as the pose-pair importers require).
Rigid3 RigidFromArray(const py::handle& h, const std::string& what) {
  Eigen::Matrix4d T;
  try {
    T = h.cast<Eigen::Matrix4d>();
  } catch (const py::cast_error&) {
    throw InputError("(session)", what, "expected a 4x4 array of numbers");
  }
  const std::string problem = RigidMatrixProblem(T);
  if (!problem.empty()) throw InputError("(session)", what, problem);
  return Rigid3::FromMatrix(T);
}

Board BoardFromDict(const py::dict& d) {
  Board b;
  if (d.contains("marker")) {
    const py::dict m = d["marker"].cast<py::dict>();
    b.marker.dictionary =
        Get<std::string>(m, "dictionary", b.marker.dictionary);
    b.marker.id = Get<int>(m, "id", b.marker.id);
    b.marker.size = Get<double>(m, "size", b.marker.size);
  }
  b.mount = Get<std::string>(d, "mount", b.mount);
  if (d.contains("dot_xyz")) {
    const Eigen::MatrixXd xyz = Rows3(d["dot_xyz"], "board.dot_xyz");
    std::vector<int> ids;
    if (d.contains("dot_ids"))
      ids = d["dot_ids"].cast<std::vector<int>>();
    else
      for (int i = 0; i < xyz.rows(); ++i) ids.push_back(i);
    if (ids.size() != static_cast<size_t>(xyz.rows()))
      throw InputError("(session)", "board.dot_ids",
                       "expected one id per row of dot_xyz");
    for (size_t i = 0; i < ids.size(); ++i)
      b.dots.push_back(
          Dot{ids[i], xyz.row(static_cast<Eigen::Index>(i)).transpose()});
  }
  if (d.contains("top") && !d["top"].is_none()) {
    TopPoint top;
    if (!py::isinstance<py::bool_>(d["top"]))
      top.xyz = Rows3(d["top"], "board.top").row(0).transpose();
    if (!py::isinstance<py::bool_>(d["top"]) || d["top"].cast<bool>())
      b.top = top;
  }
  if (d.contains("tolerance")) {
    const py::dict t = d["tolerance"].cast<py::dict>();
    b.tolerance.in_plane = Get<double>(t, "in_plane", b.tolerance.in_plane);
    b.tolerance.flatness = Get<double>(t, "flatness", b.tolerance.flatness);
  }
  return b;
}

// {"name", "touch_sigma", "dots": N ids, "xyz": Nx3 (one sample per touch),
//  "top": 3 or Kx3 samples, "touches": [{"dot": id or "top", "samples": Kx3}]}
Arm ArmFromDict(const py::dict& d, size_t index) {
  const std::string where = "arms[" + std::to_string(index) + "]";
  Arm a;
  a.name = Get<std::string>(d, "name", "");
  a.touch_sigma = Get<double>(d, "touch_sigma", a.touch_sigma);
  if (d.contains("xyz")) {
    const Eigen::MatrixXd xyz = Rows3(d["xyz"], where + ".xyz");
    const std::vector<int> ids = d.contains("dots")
                                     ? d["dots"].cast<std::vector<int>>()
                                     : std::vector<int>{};
    if (ids.size() != static_cast<size_t>(xyz.rows()))
      throw InputError("(session)", where + ".dots",
                       "expected one dot id per row of xyz");
    for (size_t i = 0; i < ids.size(); ++i) {
      Touch t;
      t.dot = ids[i];
      t.samples.push_back(xyz.row(static_cast<Eigen::Index>(i)).transpose());
      a.touches.push_back(t);
    }
  }
  if (d.contains("touches")) {
    for (const py::handle h : d["touches"].cast<py::list>()) {
      const py::dict td = h.cast<py::dict>();
      Touch t;
      if (py::isinstance<py::str>(td["dot"])) {
        if (td["dot"].cast<std::string>() != "top")
          throw InputError("(session)", where + ".touches.dot",
                           "expected a dot id or \"top\"");
        t.is_top = true;
      } else {
        t.dot = td["dot"].cast<int>();
      }
      const Eigen::MatrixXd s =
          Rows3(td["samples"], where + ".touches.samples");
      for (int i = 0; i < s.rows(); ++i)
        t.samples.push_back(s.row(i).transpose());
      a.touches.push_back(t);
    }
  }
  if (d.contains("top") && !d["top"].is_none()) {
    Touch t;
    t.is_top = true;
    const Eigen::MatrixXd s = Rows3(d["top"], where + ".top");
    for (int i = 0; i < s.rows(); ++i)
      t.samples.push_back(s.row(i).transpose());
    a.touches.push_back(t);
  }
  return a;
}

Camera CameraFromDict(const py::dict& d) {
  Camera c;
  c.name = Get<std::string>(d, "name", c.name);
  c.mount = Get<std::string>(d, "mount", c.mount);
  c.color.width = Get<int>(d, "width", c.color.width);
  c.color.height = Get<int>(d, "height", c.color.height);
  c.color.fx = Get<double>(d, "fx", c.color.fx);
  c.color.fy = Get<double>(d, "fy", c.color.fy);
  c.color.cx = Get<double>(d, "cx", c.color.cx);
  c.color.cy = Get<double>(d, "cy", c.color.cy);
  if (d.contains("distortion")) {
    const std::vector<double> k = d["distortion"].cast<std::vector<double>>();
    if (k.size() != 5)
      throw InputError("(session)", "camera.distortion",
                       "expected 5 values: k1 k2 p1 p2 k3");
    std::copy(k.begin(), k.end(), c.color.distortion.begin());
  }
  c.depth.scale = Get<double>(d, "depth_scale", c.depth.scale);
  c.depth.aligned_to_color =
      Get<bool>(d, "aligned_to_color", c.depth.aligned_to_color);
  c.depth.subpixel = Get<double>(d, "subpixel", c.depth.subpixel);
  c.depth.baseline = Get<double>(d, "baseline", c.depth.baseline);
  c.corner_sigma_px = Get<double>(d, "corner_sigma_px", c.corner_sigma_px);
  return c;
}

std::string ViewFile(const char* folder, size_t i) {
  char name[32];
  std::snprintf(name, sizeof(name), "%s/%03zu.png", folder, i);
  return name;
}

PySession SessionFromPythonUnchecked(const std::string& name,
                                     const py::dict& board,
                                     const py::list& arms,
                                     const std::optional<py::dict>& camera,
                                     const py::list& views);

// Session(...): any value of the wrong Python type is an InputError too.
PySession SessionFromPython(const std::string& name, const py::dict& board,
                            const py::list& arms,
                            const std::optional<py::dict>& camera,
                            const py::list& views) {
  try {
    return SessionFromPythonUnchecked(name, board, arms, camera, views);
  } catch (const py::cast_error& e) {
    throw InputError("(session)", "",
                     std::string("a value has the wrong type: ") + e.what());
  }
}

PySession SessionFromPythonUnchecked(const std::string& name,
                                     const py::dict& board,
                                     const py::list& arms,
                                     const std::optional<py::dict>& camera,
                                     const py::list& views) {
  PySession s;
  s.session.name = name;
  s.session.board = BoardFromDict(board);
  size_t k = 0;
  for (const py::handle h : arms)
    s.session.arms.push_back(ArmFromDict(h.cast<py::dict>(), k++));
  if (camera) s.session.camera = CameraFromDict(*camera);
  k = 0;
  for (const py::handle h : views) {
    const py::dict v = h.cast<py::dict>();
    if (!v.contains("color") || v["color"].is_none())
      throw InputError("(session)", "views[" + std::to_string(k) + "].color",
                       "missing: every view needs its colour image");
    View view;
    view.color = ViewFile("color", k);
    s.color.push_back(ImageFromArray(v["color"].cast<py::array>(), false, k));
    if (v.contains("depth") && !v["depth"].is_none()) {
      view.depth = ViewFile("depth", k);
      s.depth.push_back(ImageFromArray(v["depth"].cast<py::array>(), true, k));
    } else {
      s.depth.emplace_back();
    }
    if (v.contains("arm_pose") && !v["arm_pose"].is_none())
      view.arm_pose = RigidFromArray(
          v["arm_pose"], "views[" + std::to_string(k) + "].arm_pose");
    s.session.views.push_back(view);
    ++k;
  }
  ValidateSession(s.session);
  return s;
}

// Writes session.yaml and the images of an in-memory session into dir (a
// new or empty folder), PNG at the simulator's compression level, so that a
// simulated session saved here equals simulate-session's folder.
void WriteInMemory(const PySession& s, const fs::path& dir) {
  if (s.truth) {
    SimulatedSession sim{s.session, *s.truth, s.color, s.depth};
    WriteSimulatedSession(sim, dir, false);
    return;
  }
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec))
    throw OutputError("output folder " + dir.string() +
                      " is not empty; choose another folder");
  fs::create_directories(dir / "color", ec);
  if (!ec && std::any_of(s.depth.begin(), s.depth.end(),
                         [](const cv::Mat& m) { return !m.empty(); }))
    fs::create_directories(dir / "depth", ec);
  if (ec)
    throw OutputError("cannot create " + dir.string() + ": " + ec.message());
  constexpr int kPngLevel = 9;
  for (size_t i = 0; i < s.session.views.size(); ++i) {
    WritePngFile(dir / s.session.views[i].color, s.color[i], false, kPngLevel);
    if (!s.depth[i].empty())
      WritePngFile(dir / s.session.views[i].depth, s.depth[i], false,
                   kPngLevel);
  }
  SaveSession(s.session, dir,
              false);  // last: a folder with session.yaml is complete
}

// Session.save(dir): an in-memory session is written; a loaded one is
// copied (session.yaml and its images, byte for byte). Returns the saved
// session (loaded back from dir).
void SaveTo(PySession& s, const fs::path& dir) {
  if (s.InMemory()) {
    WriteInMemory(s, dir);
  } else {
    std::error_code ec;
    if (fs::exists(dir, ec) && !fs::is_empty(dir, ec))
      throw OutputError("output folder " + dir.string() +
                        " is not empty; choose another folder");
    for (const View& v : s.session.views)
      for (const std::string& f : {v.color, v.depth}) {
        if (f.empty()) continue;
        fs::create_directories((dir / f).parent_path());
        fs::copy_file(s.session.dir / f, dir / f,
                      fs::copy_options::overwrite_existing);
      }
    SaveSession(s.session, dir, false);
  }
}

// A temporary folder, removed when this goes out of scope.
struct TempFolder {
  fs::path path;
  TempFolder() {
    std::string pattern =
        (fs::temp_directory_path() / "touchcal-py.XXXXXX").string();
    if (!mkdtemp(pattern.data()))
      throw OutputError("cannot create a temporary folder");
    path = pattern;
  }
  ~TempFolder() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// The session as the library reads it: loaded from disk (an in-memory one
// is saved into tmp first).
Session OnDisk(const PySession& s, std::optional<TempFolder>& tmp) {
  if (!s.InMemory()) return s.session;
  tmp.emplace();
  WriteInMemory(s, tmp->path / "session");
  return LoadSession(tmp->path / "session");
}

// ---- options (refine-calibration's flags, same defaults and units)
// -----------

struct CalibrateArgs {
  PipelineOptions options;
  std::vector<TouchSelector> exclude;
};

CalibrateArgs ParseCalibrateOptions(const std::string& method,
                                    const py::kwargs& kw) {
  CalibrateArgs a;
  PipelineOptions& o = a.options;
  o.method = ParseMethod(method, "method");
  std::string loss = "huber";
  double loss_scale = 3.0, outlier_threshold = 4.0, arm_pose_sigma_mm = 1.0,
         arm_pose_sigma_deg = 2.0e-3 * 180 / M_PI,
         depth_scale_prior_percent = 3.0, depth_static_fraction = 0.75;
  bool use_depth = true, covariance = true, estimate_noise = true,
       estimate_depth_scale = true;
  for (const auto& [k, v] : kw) {
    const std::string key = k.cast<std::string>();
    if (key == "loss")
      loss = v.cast<std::string>();
    else if (key == "loss_scale")
      loss_scale = v.cast<double>();
    else if (key == "outlier_threshold")
      outlier_threshold = v.cast<double>();
    else if (key == "use_depth")
      use_depth = v.cast<bool>();
    else if (key == "covariance")
      covariance = v.cast<bool>();
    else if (key == "arm_pose_sigma_mm")
      arm_pose_sigma_mm = v.cast<double>();
    else if (key == "arm_pose_sigma_deg")
      arm_pose_sigma_deg = v.cast<double>();
    else if (key == "estimate_noise")
      estimate_noise = v.cast<bool>();
    else if (key == "estimate_depth_scale")
      estimate_depth_scale = v.cast<bool>();
    else if (key == "depth_scale_prior_percent")
      depth_scale_prior_percent = v.cast<double>();
    else if (key == "depth_static_fraction")
      depth_static_fraction = v.cast<double>();
    else if (key == "exclude") {
      std::vector<std::string> items;
      if (py::isinstance<py::str>(v))
        items.push_back(v.cast<std::string>());
      else
        items = v.cast<std::vector<std::string>>();
      for (const auto& item : items)
        for (const auto& s : ParseTouchSelectors(item, "exclude"))
          a.exclude.push_back(s);
    } else {
      throw py::type_error("calibrate(): unknown option '" + key +
                           "' (the options are refine-calibration's flags)");
    }
  }
  auto check = [](bool ok, const std::string& what) {
    if (!ok) throw py::value_error(what);
  };
  check(loss_scale > 0 && std::isfinite(loss_scale),
        "loss_scale: expected a positive number of sigmas");
  check(outlier_threshold > 0 && std::isfinite(outlier_threshold),
        "outlier_threshold: expected a positive number of sigmas");
  check(arm_pose_sigma_mm >= 0 && arm_pose_sigma_deg >= 0,
        "arm_pose_sigma_mm and arm_pose_sigma_deg must be >= 0");
  check(depth_scale_prior_percent > 0 && depth_scale_prior_percent <= 50,
        "depth_scale_prior_percent must be in (0, 50]");
  check(depth_static_fraction >= 0 && depth_static_fraction <= 1,
        "depth_static_fraction must be in [0, 1]");
  // The same conversions as refine-calibration.
  o.refine.loss = ParseLoss(loss, "loss");
  o.refine.loss_scale_sigmas = loss_scale;
  o.refine.outlier_threshold_sigmas = outlier_threshold;
  o.refine.use_depth = use_depth;
  o.refine.compute_covariance = covariance;
  o.refine.arm_pose_sigma_t = arm_pose_sigma_mm * 1e-3;
  o.refine.arm_pose_sigma_r = arm_pose_sigma_deg * M_PI / 180;
  o.refine.estimate_noise = estimate_noise;
  o.refine.estimate_depth_scale = estimate_depth_scale;
  o.refine.depth_scale_prior = depth_scale_prior_percent / 100;
  o.refine.depth_static_fraction = depth_static_fraction;
  return a;
}

// refine-calibration's flow: observe, leave touches out, calibrate, state
// the session's fingerprint.
Calibration Calibrate(const PySession& s, const std::string& method,
                      const py::kwargs& kw) {
  const CalibrateArgs args = ParseCalibrateOptions(method, kw);
  std::optional<TempFolder> tmp;
  const Session session = OnDisk(s, tmp);
  py::gil_scoped_release release;
  Observations obs = Observe(session, args.options.observe);
  if (!args.exclude.empty()) ExcludeTouches(&obs, args.exclude, "exclude");
  Calibration cal = CalibrateObservations(obs, args.options);
  cal.session_fingerprint = SessionFingerprint(session);
  return cal;
}

// ---- calibrations
// ---------------------------------------------------------------

Matrix6d CovarianceOrThrow(const Calibration& c, const std::string& a,
                           const std::string& b) {
  const auto C = CovarianceOf(c, a, b);
  if (!C)
    throw CalibrationError("calibration has no covariance of " + a + "<-" + b +
                           " (method " + c.method + ")");
  return *C;
}

std::vector<Eigen::Vector3d> Points(const Eigen::MatrixXd& p) {
  if (p.cols() != 3)
    throw py::value_error("points: expected an Nx3 array (metres)");
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < p.rows(); ++i) out.push_back(p.row(i).transpose());
  return out;
}

py::list ResidualsList(const Calibration& c) {
  py::list l;
  for (const ResidualGroup& g : c.residuals) {
    py::dict d;
    d["name"] = g.name;
    d["unit"] = g.unit;
    d["count"] = g.count;
    d["rms"] = g.rms;
    d["chi2"] = g.chi2;
    d["variance_factor"] = g.variance_factor;
    l.append(d);
  }
  return l;
}

py::list OutliersList(const Calibration& c) {
  py::list l;
  for (const OutlierReport& o : c.outliers) {
    py::dict d;
    d["group"] = o.group;
    d["what"] = o.what;
    d["normalized_residual"] = o.normalized_residual;
    l.append(d);
  }
  return l;
}

py::object Compare(const PySession& s,
                   const std::optional<std::vector<std::string>>& methods,
                   const py::object& truth, bool cross_validation, int draws) {
  if (draws < 10) throw py::value_error("draws: expected at least 10");
  CompareOptions options;
  if (!truth.is_none()) {
    if (py::isinstance<Calibration>(truth))
      options.truth = truth.cast<Calibration>();
    else
      options.truth = LoadCalibration(truth.cast<fs::path>());
  }
  options.cross_validation = cross_validation;
  options.draws = draws;
  std::optional<TempFolder> tmp;
  const Session session = OnDisk(s, tmp);
  std::string json;
  {
    py::gil_scoped_release release;
    const Observations obs = Observe(session, options.pipeline.observe);
    if (options.truth) CheckCalibrationGeometry(obs, *options.truth, "truth");
    options.methods = methods ? *methods : DefaultCompareMethods(obs);
    CompareResult result = CompareCalibrations(obs, options);
    result.session_name =
        session.name.empty() ? session.dir.string() : session.name;
    json = FormatCompare(result, "json");
  }
  return py::module_::import("json").attr("loads")(json);
}

}  // namespace

PYBIND11_MODULE(touchcal, m) {
  m.doc() =
      "touchcal: calibration of dVRK arms and an RGB-D camera into one board "
      "frame "
      "(a binding over the C++ library; see the README)";
  m.attr("__version__") = VersionString();
  m.attr("version") = Version();
  m.attr("git_commit") = GitCommit();

  // Library errors keep their messages; every one is a touchcal.Error.
  static py::exception<std::runtime_error> error(m, "Error",
                                                 PyExc_RuntimeError);
  static py::exception<InputError> input_error(m, "InputError", error.ptr());
  static py::exception<CalibrationError> calibration_error(
      m, "CalibrationError", error.ptr());
  static py::exception<OutputError> output_error(m, "OutputError", error.ptr());
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(input_error.ptr(), e.what());
    } catch (const CalibrationError& e) {
      PyErr_SetString(calibration_error.ptr(), e.what());
    } catch (const OutputError& e) {
      PyErr_SetString(output_error.ptr(), e.what());
    } catch (const fs::filesystem_error& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    }
  });

  py::class_<PySession>(
      m, "Session",
      "A recorded session (touchcal-session/1): load_session(path), or built "
      "from Python data (board, arms, camera, views with numpy images)")
      .def(py::init(&SessionFromPython), py::arg("name") = "", py::arg("board"),
           py::arg("arms"), py::arg("camera") = py::none(),
           py::arg("views") = py::list(),
           "board: {'dot_ids': N ints, 'dot_xyz': Nx3, 'marker': "
           "{'dictionary', 'id', 'size'}, "
           "'top': [x, y, z] | True | None, 'tolerance': {'in_plane', "
           "'flatness'}, 'mount'}; "
           "arms: [{'name', 'touch_sigma', 'dots': N ids, 'xyz': Nx3, 'top': 3 "
           "or Kx3, "
           "'touches': [{'dot': id | 'top', 'samples': Kx3}]}]; camera: "
           "{'name', 'mount', "
           "'width', 'height', 'fx', 'fy', 'cx', 'cy', 'distortion', "
           "'depth_scale', "
           "'aligned_to_color', 'subpixel', 'baseline', 'corner_sigma_px'}; "
           "views: [{'color': "
           "HxW or HxWx3 BGR uint8, 'depth': HxW uint16 or None, 'arm_pose': "
           "4x4 or None}]. "
           "Metres. Validated like a session.yaml (InputError).")
      .def_property_readonly("name",
                             [](const PySession& s) { return s.session.name; })
      .def_property_readonly("dir",
                             [](const PySession& s) -> py::object {
                               if (s.InMemory()) return py::none();
                               return py::cast(s.session.dir);
                             })
      .def_property_readonly("arms",
                             [](const PySession& s) {
                               std::vector<std::string> names;
                               for (const Arm& a : s.session.arms)
                                 names.push_back(a.name);
                               return names;
                             })
      .def_property_readonly(
          "num_views",
          [](const PySession& s) { return s.session.views.size(); })
      .def_property_readonly("fingerprint",
                             [](const PySession& s) {
                               std::optional<TempFolder> tmp;
                               return SessionFingerprint(OnDisk(s, tmp));
                             })
      .def(
          "color_image",
          [](const PySession& s, size_t i) {
            if (i >= s.session.views.size())
              throw py::index_error("no such view");
            return ArrayFromImage(s.InMemory() ? s.color[i]
                                               : LoadColorImage(s.session, i));
          },
          py::arg("view"),
          "the colour image (in memory: as given; loaded: 8-bit grey)")
      .def(
          "depth_image",
          [](const PySession& s, size_t i) -> py::object {
            if (i >= s.session.views.size())
              throw py::index_error("no such view");
            if (s.session.views[i].depth.empty()) return py::none();
            return ArrayFromImage(s.InMemory() ? s.depth[i]
                                               : LoadDepthImage(s.session, i));
          },
          py::arg("view"))
      .def("to_yaml",
           [](const PySession& s) { return SessionToYaml(s.session); })
      .def("save", &SaveTo, py::arg("dir"),
           "Writes session.yaml and the images into dir (new or empty): PNGs "
           "of an in-memory "
           "session, copies of a loaded session's files. OutputError "
           "otherwise.");

  m.def(
      "load_session",
      [](const fs::path& path) {
        return PySession{LoadSession(path), {}, {}, {}};
      },
      py::arg("path"),
      "Loads and validates <path>/session.yaml (InputError naming file and "
      "field)");

  py::class_<Calibration>(
      m, "Calibration",
      "A calibration result or ground truth (touchcal-calibration/1)")
      .def_readonly("method", &Calibration::method)
      .def_readonly("reference", &Calibration::reference)
      .def_property_readonly("status",
                             [](const Calibration& c) {
                               return std::string(SolveStatusName(c.status));
                             })
      .def_readonly("touchcal_version", &Calibration::touchcal_version)
      .def_readonly("session_fingerprint", &Calibration::session_fingerprint)
      .def_readonly("variance_factor", &Calibration::variance_factor)
      .def_readonly("warnings", &Calibration::warnings)
      .def_readonly("excluded_touches", &Calibration::excluded_touches)
      .def_property_readonly(
          "frames",
          [](const Calibration& c) {
            std::vector<std::pair<std::string, std::string>> f;
            for (const auto& t : c.transforms) f.push_back({t.parent, t.child});
            return f;
          },
          "(parent, child) of every transform, in the file's order")
      .def_property_readonly(
          "residuals", &ResidualsList,
          "[{'name', 'unit', 'count', 'rms', 'chi2', 'variance_factor'}]")
      .def_property_readonly("outliers", &OutliersList,
                             "[{'group', 'what', 'normalized_residual'}]")
      .def(
          "transform",
          [](const Calibration& c, const std::string& parent,
             const std::string& child) {
            return RelativeTransform(c, parent, child).matrix();
          },
          py::arg("parent"), py::arg("child"),
          "T_parent_child as a 4x4 array (metres): a transform of the file, "
          "its inverse, a "
          "relative transform, or via the reference frame")
      .def(
          "covariance",
          [](const Calibration& c, const std::string& parent,
             const std::string& child) -> py::object {
            const auto C = CovarianceOf(c, parent, child);
            if (!C) return py::none();
            return py::cast(Matrix6d(*C));
          },
          py::arg("parent"), py::arg("child"),
          "6x6 covariance of T_parent_child, the file's convention ([tx ty tz "
          "rx ry rz], parent "
          "frame, R = Exp(r) R_hat), or None")
      .def(
          "relative",
          [](const Calibration& c, const std::string& a, const std::string& b) {
            py::dict d;
            d["parent"] = a;
            d["child"] = b;
            d["T"] = RelativeTransform(c, a, b).matrix();
            const auto C = CovarianceOf(c, a, b);
            d["covariance"] = C ? py::cast(Matrix6d(*C)) : py::none();
            return d;
          },
          py::arg("a"), py::arg("b"),
          "{'parent': a, 'child': b, 'T': 4x4 T_a_b, 'covariance': 6x6 or "
          "None}")
      .def(
          "point_transfer_sigma",
          [](const Calibration& c, const std::string& a, const std::string& b,
             const Eigen::MatrixXd& points) {
            const Rigid3 T = RelativeTransform(c, a, b);
            const Matrix6d C = CovarianceOrThrow(c, a, b);
            const auto p = Points(points);
            Eigen::VectorXd sigma(static_cast<Eigen::Index>(p.size()));
            for (size_t i = 0; i < p.size(); ++i)
              sigma[static_cast<Eigen::Index>(i)] =
                  PredictedTransferRms(T, C, Rigid3::Identity(), {p[i]});
            return sigma;
          },
          py::arg("a"), py::arg("b"), py::arg("points"),
          "Per point p (Nx3, frame b, m): the RMS error sqrt(trace(J C J^T)) "
          "of T_a_b * p "
          "predicted by the covariance C of T_a_b, m (metrics.h "
          "PredictedTransferRms)")
      .def(
          "point_transfer_bound",
          [](const Calibration& c, const std::string& a, const std::string& b,
             const Eigen::MatrixXd& points, double quantile, int draws,
             uint32_t seed) {
            if (!(quantile > 0 && quantile < 1))
              throw py::value_error("quantile: expected (0, 1)");
            if (draws < 10)
              throw py::value_error("draws: expected at least 10");
            const Rigid3 T = RelativeTransform(c, a, b);
            const Matrix6d C = CovarianceOrThrow(c, a, b);
            const auto p = Points(points);
            std::vector<double> e;
            for (const Vector6d& d : CovarianceDraws(C, draws, seed)) {
              const Rigid3 Td = Perturb(T, d);
              for (const auto& x : p) e.push_back((Td * x - T * x).norm());
            }
            if (e.empty()) return 0.0;
            const size_t k = std::min(e.size() - 1,
                                      static_cast<size_t>(quantile * e.size()));
            std::nth_element(
                e.begin(), e.begin() + static_cast<std::ptrdiff_t>(k), e.end());
            return e[k];
          },
          py::arg("a"), py::arg("b"), py::arg("points"),
          py::arg("quantile") = 0.95, py::arg("draws") = 500,
          py::arg("seed") = 1,
          "The quantile of the point-transfer error |T' p - T p| over the "
          "points (Nx3, frame b) "
          "and draws T' = Perturb(T_a_b, d), d ~ N(0, C) (compare.h "
          "CovarianceDraws), m")
      .def(
          "save",
          [](const Calibration& c, const fs::path& path, bool overwrite) {
            SaveCalibration(c, path, overwrite);
          },
          py::arg("path"), py::arg("overwrite") = true,
          "Atomic write of the calibration file")
      .def("to_yaml",
           [](const Calibration& c) { return CalibrationToYaml(c); });

  m.def(
      "load_calibration", [](const fs::path& p) { return LoadCalibration(p); },
      py::arg("path"));
  m.def("calibrate", &Calibrate, py::arg("session"),
        py::arg("method") = "refined",
        "calibrate(session, method='refined', **options) -> Calibration, as "
        "refine-calibration "
        "--session DIR --method METHOD; options are its flags with their "
        "defaults and units: "
        "loss, loss_scale, outlier_threshold, use_depth, covariance, "
        "arm_pose_sigma_mm, "
        "arm_pose_sigma_deg, estimate_noise, estimate_depth_scale, "
        "depth_scale_prior_percent, "
        "depth_static_fraction, exclude (['PSM1:3', 'PSM2:top'])");
  m.def("compare", &Compare, py::arg("session"),
        py::arg("methods") = py::none(), py::arg("truth") = py::none(),
        py::arg("cross_validation") = true, py::arg("draws") = 1000,
        "compare-calibrations --format json as plain dicts and lists; truth: a "
        "Calibration or "
        "a file path");
  m.def(
      "simulate",
      [](const std::string& scenario, uint32_t seed) {
        const Scenario sc = ResolveScenario(scenario);
        std::mt19937 rng(seed);
        SimulatedSession sim;
        {
          py::gil_scoped_release release;
          sim = SimulateSession(sc, rng);
        }
        return py::make_tuple(
            PySession{sim.session, sim.color, sim.depth, sim.truth},
            sim.truth.truth);
      },
      py::arg("scenario"), py::arg("seed") = 1,
      "simulate(scenario, seed) -> (Session in memory, truth Calibration), as "
      "simulate-session "
      "--scenario NAME|FILE --seed N (save(dir) writes its files, "
      "ground_truth.yaml included)");
  m.def("workspace_points", &WorkspacePoints, py::arg("radius") = 0.050,
        py::arg("height") = 0.050, py::arg("step") = 0.010,
        "The workspace of the paper's checks, board frame (list of 3-vectors)");
  m.def("methods", &KnownMethods, "Every method name");
  m.def(
      "read_png",
      [](const fs::path& path) { return ArrayFromImage(ReadPngFile(path)); },
      py::arg("path"),
      "A PNG as a numpy array (HxW uint8 or uint16, HxWx3 BGR uint8), as the "
      "library reads "
      "session images (png_io.h); InputError naming the path");
}
