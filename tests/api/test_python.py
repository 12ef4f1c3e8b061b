"""ctest's python_api: the Python module `omnidist` (PYTHONPATH=<build>/python)
against the command line on the fixture of tests/api/make_fixture.sh:
Detector.detect gives `omnidist detect`'s detections.jsonl, Tracker.update
`omnidist track`'s tracks.jsonl, evaluate() `omnidist eval`'s metrics.json
as a dict; train(config, **overrides) runs and calls back; errors are
Python exceptions naming what is wrong."""
import json
import os
import shutil
import tempfile
import unittest

import numpy as np

import omnidist

FIXTURE = os.environ["OMNIDIST_API_FIXTURE"]


def settings():
    out = {}
    with open(os.path.join(FIXTURE, "settings.env")) as f:
        for line in f:
            key, _, value = line.strip().partition("=")
            out[key] = value.strip('"')
    return out


S = settings()
CONF = float(S["CONF"])
PRECISION = S["PRECISION"]
TRACK = dict(w.split("=", 1) for w in S["TRACK"].split())


def read_image(path):
    """An H x W x 3 uint8 BGR array, as cv2.imread gives (without needing cv2)."""
    image = omnidist.read_image(path)
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    return image


def json_lines(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def images(folder):
    return sorted(os.path.join(folder, n) for n in os.listdir(folder) if n.endswith((".png", ".jpg")))


def f32(x):
    return float(np.float32(x))


class DetectTrack(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.det = omnidist.Detector(S["WEIGHTS"], conf=CONF, precision=PRECISION)

    def test_detect_equals_omnidist_detect(self):
        cli = {}
        for d in json_lines(os.path.join(FIXTURE, "cli/detect/detections.jsonl")):
            cli.setdefault(d["image"], []).append(d)
        n = 0
        paths = images(S["IMAGES"])
        for path in paths:
            stem = os.path.splitext(os.path.basename(path))[0]
            objects = self.det.detect(read_image(path))
            expected = cli.get(stem, [])
            self.assertEqual(len(objects), len(expected), stem)
            for o, e in zip(objects, expected):
                self.assertEqual((o.cls, o.name), (e["class"], e["name"]))
                self.assertEqual(o.score, f32(e["score"]))
                self.assertEqual(o.box, tuple(f32(v) for v in e["bbox"]))
                self.assertEqual(o.distance, f32(e["distance"]) if "distance" in e else None)
                self.assertEqual(o.interval, tuple(f32(v) for v in e["distance_interval"])
                                 if "distance_interval" in e else None)
                self.assertIsNotNone(o.camera_height)
            n += len(objects)
        self.assertGreater(n, 0)
        self.assertEqual(self.det.names, ["person", "car"])
        # A list of images gives each one's objects.
        batch = [read_image(p) for p in paths[:2]]
        for objects, image in zip(self.det.detect(batch), batch):
            self.assertEqual([o.score for o in objects], [o.score for o in self.det.detect(image)])
        # A non-contiguous view is the same image.
        image = read_image(paths[0])
        view = np.ascontiguousarray(image[:, ::-1])[:, ::-1]
        self.assertEqual([o.box for o in self.det.detect(view)], [o.box for o in self.det.detect(image)])
        self.assertEqual([o.box for o in self.det.detect((view,))[0]], [o.box for o in self.det.detect(image)])
        drawn = self.det.draw(image, self.det.detect(image))
        self.assertEqual(drawn.shape, image.shape)
        self.assertTrue((drawn != image).any())

    def test_tracker_equals_omnidist_track(self):
        det = omnidist.Detector(S["WEIGHTS"], conf=CONF, precision=PRECISION, **TRACK)
        tracker = omnidist.Tracker(det, fps=float(S["FPS"]))
        cli = json_lines(os.path.join(FIXTURE, "cli/track/tracks.jsonl"))
        frames = images(S["FRAMES"])
        self.assertEqual(len(frames), len(cli))
        rows = 0
        for k, path in enumerate(frames):
            tracks = tracker.update(det.detect(read_image(path)), k / float(S["FPS"]))
            expected = cli[k]["tracks"]
            self.assertEqual(len(tracks), len(expected), f"frame {k}")
            for t, e in zip(tracks, expected):
                self.assertEqual((t.id, t.cls, t.name, t.age), (e["id"], e["class"], e["name"], e["age"]))
                self.assertEqual(t.box, tuple(f32(v) for v in e["box"]))
                self.assertEqual(t.score, f32(e["score"]))
                self.assertEqual(t.distance, f32(e["distance"]) if "distance" in e else None)
                if "distance" in e:
                    self.assertEqual(t.range_rate, f32(e["range_rate"]))
            rows += len(tracks)
        self.assertGreater(rows, 0)
        self.assertEqual(tracker.frame, len(frames))

    def test_objects_of_your_own(self):
        # Track keyword settings with __ for the dot; a detector of your own gives Objects.
        tracker = omnidist.Tracker(fps=10, track__new_track_thresh=0.5)
        for k in range(3):
            a = omnidist.Object((10 + 2 * k, 10, 30 + 2 * k, 40), cls=0, score=0.9, distance=5.0 - 0.1 * k)
            tracks = tracker.update([a])
        self.assertEqual(len(tracks), 1)
        self.assertEqual(tracks[0].id, 1)
        self.assertAlmostEqual(tracks[0].distance, 4.8, delta=0.1)
        self.assertEqual(tracker.update([a], 0.2), [])  # frame 2's time again: a repeated frame

    def test_errors(self):
        with self.assertRaisesRegex(RuntimeError, "no_such.ckpt"):
            omnidist.Detector("no_such.ckpt")
        with self.assertRaisesRegex(RuntimeError, "detect.cnf"):
            omnidist.Detector(S["WEIGHTS"], detect__cnf=0.3)
        with self.assertRaisesRegex(ValueError, "H x W x 3"):
            self.det.detect(np.zeros((8, 8), np.uint8))
        with self.assertRaisesRegex(RuntimeError, "Object.score"):
            omnidist.Tracker().update([omnidist.Object((0, 0, 4, 4), score=3)])


class EvaluateTrain(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="omnidist_py_")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def test_evaluate_equals_omnidist_eval(self):
        m = omnidist.evaluate(S["WEIGHTS"], split="test", out=os.path.join(self.dir, "e"), precision=PRECISION)
        with open(os.path.join(FIXTURE, "cli/eval/metrics.json")) as f:
            cli = json.load(f)
        self.assertIsInstance(m, dict)
        self.assertEqual(m["overall"], cli["overall"])
        self.assertEqual(m["per_class"], cli["per_class"])
        self.assertIn("map50", m["overall"])
        p = omnidist.evaluate_predictions(os.path.join(FIXTURE, "cli/detect/detections.jsonl"), S["DATA"], "test",
                                          out=os.path.join(self.dir, "p"))
        with open(os.path.join(FIXTURE, "cli/eval_pred/metrics.json")) as f:
            self.assertEqual(p["overall"], json.load(f)["overall"])

    def test_train_with_overrides(self):
        seen = []
        r = omnidist.train(on_epoch_end=lambda e: seen.append(e) or e["epoch"] < 0,
                           project=os.path.join(self.dir, "runs"), name="py",
                           data__dataset=S["DATA"], data__imgsz=64, data__workers=1, data__max_images=8,
                           model__cfg="yolov7-tiny", train__batch=4, train__nbs=4, train__epochs=2,
                           train__max_iters=1, train__plots=False, hyp__warmup_epochs=0, hyp__warmup_min_iters=0,
                           hyp__mosaic=0, **{"eval.batch": 4})
        self.assertEqual(r["run_dir"], os.path.join(self.dir, "runs", "py"))
        self.assertEqual(r["epochs_done"], 1)
        self.assertTrue(r["early_stopped"])
        self.assertEqual([e["epoch"] for e in seen], [0])
        self.assertGreater(seen[0]["metrics"]["train/box"], 0)
        self.assertTrue(os.path.exists(r["best_ckpt"]))
        with open(os.path.join(r["run_dir"], "config.yaml")) as f:
            self.assertIn("max_images: 8", f.read())
        with self.assertRaisesRegex(RuntimeError, "train.epochz"):
            omnidist.train(train__epochz=1)


if __name__ == "__main__":
    unittest.main(verbosity=2)
