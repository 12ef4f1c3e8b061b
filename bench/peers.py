"""Times exported ONNX files in ONNX Runtime and OpenVINO (bench/peers.sh).

    peers.py --fp32 MODEL.onnx --int8 MODEL-int8.onnx --size 640 --threads 2 --iters 10 [--warmup 2]

Batch 1, forward only (the graph's decode included, no NMS), random input
in [0, 1]; the paths are timed interleaved round by round, so that load from
other processes hits them alike. Prints one line per path:
"peer <path> <size> median_ms <ms> min_ms <ms> n <iters>".

Paths: ONNX Runtime fp32 and int8 QDQ (CPU execution provider, all graph
optimisations, intra-op threads = --threads, sequential); OpenVINO fp32
(INFERENCE_PRECISION_HINT f32), bf16 (hint bf16, on the fp32 file) and
int8 QDQ (the plugin's default precision for what is not quantized), each
with PERFORMANCE_HINT LATENCY and INFERENCE_NUM_THREADS = --threads. The
OpenVINO bf16 path is left out where the CPU plugin has no BF16 capability.
"""
import argparse
import statistics
import time

import numpy as np


def ort_session(path, threads):
    import onnxruntime as ort
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    sess = ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])
    name = sess.get_inputs()[0].name
    outs = [o.name for o in sess.get_outputs()]
    return lambda x: sess.run(outs, {name: x})


def ov_model(core, path, threads, precision):
    cfg = {"PERFORMANCE_HINT": "LATENCY", "INFERENCE_NUM_THREADS": threads, "NUM_STREAMS": 1}
    if precision:
        cfg["INFERENCE_PRECISION_HINT"] = precision
    compiled = core.compile_model(core.read_model(path), "CPU", cfg)
    req = compiled.create_infer_request()
    return lambda x: req.infer({0: x})


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fp32", required=True)
    ap.add_argument("--int8", required=True)
    ap.add_argument("--size", type=int, required=True)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--iters", type=int, default=10)
    ap.add_argument("--warmup", type=int, default=2)
    a = ap.parse_args()

    import onnxruntime
    import openvino as ov
    core = ov.Core()
    caps = core.get_property("CPU", "OPTIMIZATION_CAPABILITIES")
    print(f"# onnxruntime {onnxruntime.__version__}  openvino {ov.get_version()}  CPU plugin capabilities {' '.join(caps)}")
    paths = {
        "ort-fp32": ort_session(a.fp32, a.threads),
        "ort-int8": ort_session(a.int8, a.threads),
        "ov-fp32": ov_model(core, a.fp32, a.threads, "f32"),
        "ov-int8": ov_model(core, a.int8, a.threads, None),
    }
    if "BF16" in caps:
        paths["ov-bf16"] = ov_model(core, a.fp32, a.threads, "bf16")
    x = np.random.default_rng(0).random((1, 3, a.size, a.size), dtype=np.float32)
    for run in paths.values():
        for _ in range(a.warmup):
            run(x)
    ms = {k: [] for k in paths}
    for _ in range(a.iters):
        for k, run in paths.items():
            t0 = time.perf_counter()
            run(x)
            ms[k].append((time.perf_counter() - t0) * 1e3)
    for k, v in ms.items():
        print(f"peer {k} {a.size} median_ms {statistics.median(v):.2f} min_ms {min(v):.2f} n {len(v)}")


if __name__ == "__main__":
    main()
