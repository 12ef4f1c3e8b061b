"""Run an ONNX file with ONNX Runtime on a raw float32 input (the suite's check
of what `omnidist export` writes, tests/export/test_onnx_runtime.cpp).

    ort_run.py MODEL.onnx X.bin OUT

X.bin.json holds {"shape": [...]}; writes OUT.<output>.bin (float32 or int64,
C order) for every graph output and OUT.json describing them.
"""
import json
import sys

import numpy as np
import onnxruntime as ort


def main(model, inp, out):
    shape = json.load(open(inp + ".json"))["shape"]
    x = np.fromfile(inp, dtype=np.float32).reshape(shape)
    sess = ort.InferenceSession(model, providers=["CPUExecutionProvider"])
    names = [o.name for o in sess.get_outputs()]
    desc = {}
    for name, a in zip(names, sess.run(names, {"images": x})):
        kind = "int64" if a.dtype == np.int64 else "float32"
        np.ascontiguousarray(a, dtype=np.int64 if kind == "int64" else np.float32).tofile(f"{out}.{name}.bin")
        desc[name] = {"shape": list(a.shape), "dtype": kind}
    json.dump({"outputs": desc, "onnxruntime": ort.__version__,
               "metadata": dict(sess.get_modelmeta().custom_metadata_map)}, open(out + ".json", "w"))


if __name__ == "__main__":
    main(*sys.argv[1:4])
