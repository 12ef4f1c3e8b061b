// The Python module `omnidist` (docs/api.md "Python"): the public C++ API
// (omnidist/omnidist.hpp) through pybind11. Images are NumPy H x W x 3 uint8
// BGR arrays (as cv2.imread gives); config keys are `key=value` overrides,
// given as keyword arguments with `__` for the dot (train__epochs=3) or as
// a dict (**{"train.epochs": 3}).
//
//   import omnidist, cv2
//   det = omnidist.Detector("best.ckpt", conf=0.3)
//   for o in det.detect(cv2.imread("frame.jpg")):
//       print(o.name, o.score, o.distance, o.interval)
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "omnidist/omnidist.hpp"

namespace py = pybind11;

namespace {

// A config value as YAML text: Python's True/False as true/false, lists as
// flow sequences, everything else as str() gives it.
std::string yaml_value(const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (v.is_none()) return "null";
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    std::string s = "[";
    bool first = true;
    for (const auto& x : v) {
      s += (first ? "" : ", ") + yaml_value(x);
      first = false;
    }
    return s + "]";
  }
  return py::str(v).cast<std::string>();
}

// Keyword arguments as overrides: `a__b=1` and `**{"a.b": 1}` both give "a.b=1".
std::vector<std::string> overrides_of(const py::kwargs& kw) {
  std::vector<std::string> out;
  for (const auto& [k, v] : kw) {
    std::string key = py::str(k).cast<std::string>();
    for (auto at = key.find("__"); at != std::string::npos; at = key.find("__")) key.replace(at, 2, ".");
    out.push_back(key + "=" + yaml_value(v));
  }
  return out;
}

// A NumPy H x W x 3 uint8 image as a cv::Mat over the same memory (the array
// outlives the call that uses it).
cv::Mat as_mat(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& a) {
  if (a.ndim() != 3 || a.shape(2) != 3)
    throw py::value_error("expects an H x W x 3 uint8 BGR image (as cv2.imread gives), got an array of " +
                          std::to_string(a.ndim()) + " dimension(s)");
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC3, const_cast<uint8_t*>(a.data()));
}

py::tuple box_tuple(const omnidist::Box& b) { return py::make_tuple(b.x1, b.y1, b.x2, b.y2); }

omnidist::Box box_of(const py::sequence& s) {
  if (py::len(s) != 4) throw py::value_error("box: expects (x1, y1, x2, y2)");
  return {s[0].cast<float>(), s[1].cast<float>(), s[2].cast<float>(), s[3].cast<float>()};
}

// JSON text as Python objects (metrics.json as a dict).
py::object from_json(const std::string& text) { return py::module_::import("json").attr("loads")(text); }

// A BGR image as a new H x W x 3 uint8 array.
py::array_t<uint8_t> to_array(const cv::Mat& bgr) {
  py::array_t<uint8_t> a(std::vector<py::ssize_t>{bgr.rows, bgr.cols, 3});
  cv::Mat view(bgr.rows, bgr.cols, CV_8UC3, a.mutable_data());
  bgr.copyTo(view);
  return a;
}

py::dict train_dict(const omnidist::TrainResult& r) {
  py::dict d;
  d["run_dir"] = r.run_dir;
  d["last_ckpt"] = r.last_ckpt;
  d["best_ckpt"] = r.best_ckpt;
  d["epochs_done"] = r.epochs_done;
  d["best_epoch"] = r.best_epoch;
  d["best_fitness"] = r.best_fitness;
  d["early_stopped"] = r.early_stopped;
  return d;
}

void bind_object(py::module_& m) {
  py::class_<omnidist::Object>(m, "Object", "A detected object: box, class, score, distance (m) and its interval.")
      .def(py::init([](const py::sequence& box, int cls, float score, std::optional<float> distance,
                       std::string name, std::optional<std::pair<float, float>> interval,
                       std::optional<float> distance_sigma) {
             omnidist::Object o;
             o.box = box_of(box);
             o.cls = cls, o.score = score, o.distance = distance, o.name = std::move(name);
             if (interval) o.interval = omnidist::DistanceInterval{interval->first, interval->second, 0};
             o.distance_sigma = distance_sigma;
             return o;
           }),
           py::arg("box"), py::arg("cls") = 0, py::arg("score") = 1.0f, py::arg("distance") = py::none(),
           py::arg("name") = "", py::arg("interval") = py::none(), py::arg("distance_sigma") = py::none(),
           "An object of your own detector, for Tracker.update.")
      .def_property_readonly("box", [](const omnidist::Object& o) { return box_tuple(o.box); },
                             "(x1, y1, x2, y2) in the image's pixels")
      .def_readonly("cls", &omnidist::Object::cls)
      .def_readonly("name", &omnidist::Object::name)
      .def_readonly("score", &omnidist::Object::score)
      .def_readonly("distance", &omnidist::Object::distance, "metres, or None")
      .def_property_readonly(
          "interval",
          [](const omnidist::Object& o) -> py::object {
            if (!o.interval) return py::none();
            return py::make_tuple(o.interval->lo, o.interval->hi);
          },
          "(lo, hi) in metres at interval_level, or None without a calibration")
      .def_property_readonly("interval_level",
                             [](const omnidist::Object& o) { return o.interval ? o.interval->level : 0.0; })
      .def_readonly("distance_sigma", &omnidist::Object::distance_sigma, "one standard deviation (m), or None")
      .def_readonly("camera_height", &omnidist::Object::camera_height, "the image's camera height (m), or None")
      .def("__repr__", [](const omnidist::Object& o) {
        return "Object(" + o.name + ", score=" + py::repr(py::float_(o.score)).cast<std::string>() +
               ", distance=" + (o.distance ? py::repr(py::float_(*o.distance)).cast<std::string>() : "None") + ")";
      });
}

void bind_detector(py::module_& m) {
  using Image = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;
  using Batch = std::vector<Image>;
  py::class_<omnidist::Detector>(m, "Detector", "A model from a checkpoint (.ckpt) or an ONNX file.")
      .def(py::init([](const std::string& weights, const std::string& device, const std::string& precision,
                       std::optional<double> conf, std::optional<double> iou, std::optional<int> max_det,
                       const std::string& distance, const std::string& data, bool fuse, const py::kwargs& kw) {
             omnidist::DetectorOptions o;
             o.device = device, o.precision = precision, o.conf = conf, o.iou = iou, o.max_det = max_det;
             o.distance = distance, o.data = data, o.fuse = fuse, o.overrides = overrides_of(kw);
             py::gil_scoped_release release;
             return std::make_unique<omnidist::Detector>(weights, o);
           }),
           py::arg("weights"), py::kw_only(), py::arg("device") = "", py::arg("precision") = "",
           py::arg("conf") = py::none(), py::arg("iou") = py::none(), py::arg("max_det") = py::none(),
           py::arg("distance") = "", py::arg("data") = "", py::arg("fuse") = true)
      .def(
          "detect",
          [](omnidist::Detector& d, const py::object& images) -> py::object {
            // A list (or tuple) is a batch; anything else one image.
            if (py::isinstance<py::list>(images) || py::isinstance<py::tuple>(images)) {
              Batch arrays;
              for (const auto& x : images) arrays.push_back(x.cast<Image>());
              std::vector<cv::Mat> mats;
              for (const auto& a : arrays) mats.push_back(as_mat(a));
              std::vector<std::vector<omnidist::Object>> out;
              {
                py::gil_scoped_release release;
                out = d.detect(mats);
              }
              return py::cast(out);
            }
            const Image array = images.cast<Image>();
            const cv::Mat m = as_mat(array);
            std::vector<omnidist::Object> out;
            {
              py::gil_scoped_release release;
              out = d.detect(m);
            }
            return py::cast(out);
          },
          py::arg("image"),
          "Objects of one H x W x 3 uint8 BGR image, by decreasing score; of a list of images, one list each.")
      .def(
          "draw",
          [](const omnidist::Detector& d, const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& image,
             const std::vector<omnidist::Object>& objects) {
            return to_array(d.draw(as_mat(image), objects));
          },
          py::arg("image"), py::arg("objects"), "The image with the objects drawn (a new array).")
      .def_property_readonly("names", &omnidist::Detector::names)
      .def_property_readonly("config", [](const omnidist::Detector& d) { return d.config_yaml(); },
                             "the resolved settings (YAML)");
}

void bind_tracker(py::module_& m) {
  py::class_<omnidist::Track>(m, "Track", "One track in one frame: filtered box, range and range rate.")
      .def_readonly("id", &omnidist::Track::id)
      .def_readonly("cls", &omnidist::Track::cls)
      .def_readonly("name", &omnidist::Track::name)
      .def_property_readonly("box", [](const omnidist::Track& t) { return box_tuple(t.box); })
      .def_readonly("score", &omnidist::Track::score)
      .def_readonly("distance", &omnidist::Track::distance, "the filtered range (m), or None")
      .def_readonly("range_rate", &omnidist::Track::range_rate, "m/s; negative: approaching")
      .def_readonly("range_sigma", &omnidist::Track::range_sigma)
      .def_readonly("measured_distance", &omnidist::Track::measured_distance)
      .def_readonly("age", &omnidist::Track::age)
      .def("__repr__", [](const omnidist::Track& t) {
        return "Track(id=" + std::to_string(t.id) + ", " + t.name +
               ", distance=" + (t.distance ? py::repr(py::float_(*t.distance)).cast<std::string>() : "None") + ")";
      });
  py::class_<omnidist::Tracker>(m, "Tracker", "ByteTrack-style tracking with each track's distance filtered.")
      .def(py::init([](const omnidist::Detector* detector, double fps, const py::kwargs& kw) {
             omnidist::TrackerOptions o;
             o.fps = fps;
             o.overrides = overrides_of(kw);
             return detector ? std::make_unique<omnidist::Tracker>(*detector, o) : std::make_unique<omnidist::Tracker>(o);
           }),
           py::arg("detector") = py::none(), py::kw_only(), py::arg("fps") = 0.0,
           "detector: take its config's track.* keys and class names; fps: the source's frame rate "
           "(0: track.fps, else 10); track__high_thresh=0.6 and the like set track.* keys.")
      .def(
          "update",
          [](omnidist::Tracker& t, const std::vector<omnidist::Object>& objects, std::optional<double> time) {
            return time ? t.update(objects, *time) : t.update(objects);
          },
          py::arg("objects"), py::arg("t") = py::none(),
          "One frame's objects at time t (s; None: the next frame) -> its confirmed tracks.")
      .def_property_readonly("frame", &omnidist::Tracker::frame);
}

void bind_functions(py::module_& m) {
  m.def(
      "read_image",
      [](const std::string& path) {
        const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
        if (img.empty()) throw std::runtime_error(path + ": cannot read or decode the image");
        return to_array(img);
      },
      py::arg("path"), "An image file as an H x W x 3 uint8 BGR array (as cv2.imread gives).");
  m.def(
      "train",
      [](const std::string& config, const py::object& on_epoch_end, const py::kwargs& kw) {
        omnidist::TrainCallbacks cb;
        // A handle, not an owning py::object: the callback is copied and
        // destroyed inside train(), without the GIL; the caller's argument
        // keeps the function alive until train() returns.
        const py::handle fn = on_epoch_end;
        if (!fn.is_none())
          cb.on_epoch_end = [fn](const omnidist::EpochInfo& e) {
            py::gil_scoped_acquire gil;
            py::dict d, metrics;
            for (const auto& [k, v] : e.metrics) metrics[py::str(k)] = v;
            d["epoch"] = e.epoch, d["epochs"] = e.epochs, d["metrics"] = metrics, d["run_dir"] = e.run_dir;
            const py::object r = fn(d);
            return r.is_none() || r.cast<bool>();
          };
        const auto ov = overrides_of(kw);
        omnidist::TrainResult r;
        {
          py::gil_scoped_release release;
          r = omnidist::train(config, ov, cb);
        }
        return train_dict(r);
      },
      py::arg("config") = "", py::kw_only(), py::arg("on_epoch_end") = py::none(),
      "Trains from an experiment file with key=value overrides as keywords (train__epochs=3, data__imgsz=64, "
      "or **{'train.epochs': 3}); on_epoch_end(info: dict) returning False stops the run. Returns the run's "
      "folders and checkpoints as a dict.");
  auto eval_options = [](const std::string& data, const std::string& split, const std::string& out,
                         const std::string& device, bool fuse, const py::kwargs& kw) {
    omnidist::EvaluateOptions o;
    o.data = data, o.split = split, o.out = out, o.device = device, o.fuse = fuse, o.overrides = overrides_of(kw);
    return o;
  };
  m.def(
      "evaluate",
      [eval_options](const std::string& weights, const std::string& data, const std::string& split,
                     const std::string& out, const std::string& device, bool fuse, const py::kwargs& kw) {
        const auto o = eval_options(data, split, out, device, fuse, kw);
        omnidist::Evaluation e;
        {
          py::gil_scoped_release release;
          e = omnidist::evaluate(weights, o);
        }
        return from_json(e.metrics_json);
      },
      py::arg("weights"), py::arg("data") = "", py::arg("split") = "", py::kw_only(), py::arg("out") = "",
      py::arg("device") = "", py::arg("fuse") = true,
      "Scores a checkpoint on a dataset split; returns metrics.json as a dict (written to out too).");
  m.def(
      "evaluate_predictions",
      [eval_options](const std::string& predictions, const std::string& data, const std::string& split,
                     const std::string& out, const std::string& config, const py::kwargs& kw) {
        auto o = eval_options(data, split, out, "", true, kw);
        o.config = config;
        omnidist::Evaluation e;
        {
          py::gil_scoped_release release;
          e = omnidist::evaluate_predictions(predictions, o);
        }
        return from_json(e.metrics_json);
      },
      py::arg("predictions"), py::arg("data") = "", py::arg("split") = "", py::kw_only(), py::arg("out") = "",
      py::arg("config") = "", "Scores a predictions file (JSON lines, as `omnidist detect` writes); returns metrics.json as a dict.");
}

}  // namespace

PYBIND11_MODULE(omnidist, m) {
  m.doc() = "OmniDist: YOLOv7 detectors with a per-object distance from a 360-degree fisheye camera";
  m.attr("__version__") = omnidist::version();
  bind_object(m);
  bind_detector(m);
  bind_tracker(m);
  bind_functions(m);
}
