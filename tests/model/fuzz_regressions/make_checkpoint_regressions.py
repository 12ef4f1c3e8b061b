#!/usr/bin/env python3
"""Writes the generated checkpoint regression files next to this script.

    python3 tests/model/fuzz_regressions/make_checkpoint_regressions.py

Plain Python 3, no torch: each file is a torch::pickle_save zip archive built
byte by byte (the opcodes LibTorch's pickler writes for our checkpoint dict,
stored zip records), so one tensor's storage, offset, sizes and strides can
say what a damaged file says. The content checksum is the loader's
(ContentHash in src/model/checkpoint.cpp, ported below) over the content as
the loader reads it, so the checksum is valid: a file stops only at the check
it is named for, and with that check removed it would load. The output is the
same on every run (fixed zip timestamps); tests/model/test_robust_checkpoint.cpp
asserts each file's exact error.

The damaged views read past their declared storage but stay inside the zip
record behind it (LibTorch sizes a storage by the element count the pickle
declares and fills it from the whole record), so the bytes the view covers
exist and their checksum is defined.
"""
import os
import struct
import zipfile

M64 = (1 << 64) - 1


class ContentHash:
    """src/model/checkpoint.cpp ContentHash, bit for bit."""

    def __init__(self):
        self.h = 0xCBF29CE484222325

    def mix(self, w):
        h = self.h
        h ^= (w + 0x9E3779B97F4A7C15 + ((h << 6) & M64) + (h >> 2)) & M64
        h = (h * 0x100000001B3) & M64
        h ^= h >> 29
        self.h = h

    def bytes(self, b):
        n = len(b)
        i = 0
        while i + 8 <= n:
            self.mix(int.from_bytes(b[i:i + 8], "little"))
            i += 8
        self.mix(int.from_bytes(b[i:], "little") ^ ((n << 56) & M64))

    def str(self, s):
        self.bytes(s.encode())

    def num(self, v):
        self.bytes(struct.pack("<d", float(v)))

    def hex(self):
        return "%016x" % self.h


# torch storage class -> (c10::toString of the dtype, element size)
DTYPES = {"FloatStorage": ("Float", 4), "ByteStorage": ("Byte", 1), "LongStorage": ("Long", 8)}


class Tensor:
    """A tensor as a file states it: its storage (class, declared element
    count, the record's bytes) and the view (offset, sizes, strides)."""

    def __init__(self, storage, record, numel=None, offset=0, sizes=None, strides=None):
        self.storage = storage
        self.dtype, self.es = DTYPES[storage]
        self.record = record
        self.numel = len(record) // self.es if numel is None else numel
        self.offset = offset
        self.sizes = [self.numel] if sizes is None else sizes
        if strides is None:  # contiguous
            strides, s = [], 1
            for n in reversed(self.sizes):
                strides.insert(0, s)
                s *= n
        self.strides = strides

    def view_bytes(self, past_record_as_zero=False):
        """The bytes the loader hashes: the view's elements in row-major order,
        each at the byte offset LibTorch's kernels compute, which wraps
        modulo 2^64 (int64 index x byte stride)."""
        out = bytearray()
        idx = [0] * len(self.sizes)
        count = 1
        for n in self.sizes:
            count *= n
        for _ in range(count):
            at = (self.offset + sum(i * s for i, s in zip(idx, self.strides))) * self.es % (1 << 64)
            b = self.record[at:at + self.es]
            if len(b) < self.es:
                assert past_record_as_zero, "view element at byte %d outside the record: its checksum is undefined" % at
                b = bytes(self.es)
            out += b
            for d in reversed(range(len(idx))):
                idx[d] += 1
                if idx[d] < self.sizes[d]:
                    break
                idx[d] = 0
        return bytes(out)


def content_checksum(c, past_record_as_zero=False):
    h = ContentHash()
    for group in ("model", "ema"):
        h.num(len(c.get(group, {})))
        for k in sorted(c.get(group, {})):
            t = c[group][k]
            h.str(k)
            h.str(t.dtype)
            for n in t.sizes:
                h.num(n)
            h.bytes(t.view_bytes(past_record_as_zero))
    h.str("")  # optimizer: none
    h.num(c["epoch"])
    h.str(c["config"])
    h.num(len(c["tensors"]))
    for k in sorted(c["tensors"]):
        t = c["tensors"][k]
        h.str(k)
        h.str(t.dtype)
        for n in t.sizes:
            h.num(n)
        h.bytes(t.view_bytes(past_record_as_zero))
    for k in sorted(c["strings"]):
        h.str(k)
        h.str(c["strings"][k])
    for k in sorted(c["scalars"]):
        h.str(k)
        h.num(c["scalars"][k])
    return h.hex()


class Pickler:
    """The opcodes torch::pickle_save (protocol 2) writes for these values."""

    def __init__(self):
        self.out = bytearray(b"\x80\x02")  # PROTO 2
        self.records = []  # (key, bytes) in order of first use

    def glob(self, module, name):
        self.out += b"c" + module.encode() + b"\n" + name.encode() + b"\n"

    def string(self, s):
        b = s.encode()
        self.out += b"X" + struct.pack("<I", len(b)) + b  # BINUNICODE

    def int(self, n):
        if 0 <= n <= 0xFF:
            self.out += b"K" + struct.pack("<B", n)  # BININT1
        elif 0 <= n <= 0xFFFF:
            self.out += b"M" + struct.pack("<H", n)  # BININT2
        elif -(1 << 31) <= n < (1 << 31):
            self.out += b"J" + struct.pack("<i", n)  # BININT
        else:
            self.out += b"\x8a\x08" + struct.pack("<q", n)  # LONG1, 8 bytes

    def float(self, v):
        self.out += b"G" + struct.pack(">d", v)  # BINFLOAT

    def tuple_of(self, items):
        self.out += b"("  # MARK
        for n in items:
            self.int(n)
        self.out += b"t"  # TUPLE

    def tensor(self, t):
        key = str(len(self.records))
        self.records.append((key, t.record))
        self.glob("torch._utils", "_rebuild_tensor_v2")
        self.out += b"(("
        self.string("storage")
        self.glob("torch", t.storage)
        self.string(key)
        self.string("cpu")
        self.int(t.numel)
        self.out += b"tQ"  # TUPLE BINPERSID
        self.int(t.offset)
        self.tuple_of(t.sizes)
        self.tuple_of(t.strides)
        self.out += b"\x89"  # NEWFALSE: requires_grad
        self.glob("collections", "OrderedDict")
        self.out += b")Rt"  # EMPTY_TUPLE REDUCE TUPLE
        self.out += b"R"  # REDUCE

    def typed_dict(self, items, type_tag, put):
        self.glob("torch.jit._pickle", "restore_type_tag")
        self.out += b"}("  # EMPTY_DICT MARK
        for k, v in items:
            self.string(k)
            put(v)
        self.out += b"u"  # SETITEMS
        self.string(type_tag)
        self.out += b"\x86R"  # TUPLE2 REDUCE


def checkpoint_bytes(c, checksum):
    p = Pickler()
    top = [("format", lambda: p.string("omnidist-checkpoint-v1")),
           ("torch_version", lambda: p.string("1.13.0")),
           ("model", lambda: p.typed_dict(c["model"].items(), "Dict[str, Tensor]", p.tensor)),
           ("epoch", lambda: p.int(c["epoch"])),
           ("config", lambda: p.string(c["config"])),
           ("tensors", lambda: p.typed_dict(c["tensors"].items(), "Dict[str, Tensor]", p.tensor)),
           ("strings", lambda: p.typed_dict(c["strings"].items(), "Dict[str, str]", p.string)),
           ("scalars", lambda: p.typed_dict(c["scalars"].items(), "Dict[str, float]", p.float)),
           ("checksum", lambda: p.string(checksum))]
    p.typed_dict(top, "Dict[str, Any]", lambda put: put())
    p.out += b"."  # STOP
    return bytes(p.out), p.records


def write_checkpoint(path, c, past_record_as_zero=False):
    pkl, records = checkpoint_bytes(c, content_checksum(c, past_record_as_zero))
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
        def put(name, data):
            z.writestr(zipfile.ZipInfo("archive/" + name, date_time=(1980, 1, 1, 0, 0, 0)), data)
        put("data.pkl", pkl)
        for key, data in records:
            put("data/" + key, data)
        put("version", b"3\n")


def floats(*v):
    return struct.pack("<%df" % len(v), *v)


def fuzz_seed(weight):
    """The fuzz target's seed checkpoint (fuzz/fuzz_checkpoint.cpp) with `weight` as m.0.weight."""
    return {"model": {"m.0.bias": Tensor("FloatStorage", floats(0, 0)), "m.0.weight": weight},
            "epoch": 1, "config": "train: {epochs: 2}\n",
            "tensors": {"rng": Tensor("ByteStorage", bytes(4))},
            "strings": {"scheduler": "cosine"}, "scalars": {"best_fitness": 0.5}}


here = os.path.dirname(os.path.abspath(__file__))
eight = floats(0, 1, 2, 3, 4, 5, 6, 7)

# A [2, 3] view at storage offset 2: elements 2..7 of a storage that declares
# 6 (24 bytes), over a record of 8 (the fuzzer's find: the offset pushed the
# view past the end of its storage and the checksum read past the buffer).
write_checkpoint(os.path.join(here, "checkpoint_hash_overflow.ckpt"),
                 fuzz_seed(Tensor("FloatStorage", eight, numel=6, offset=2, sizes=[2, 3], strides=[3, 1])))

# A [2, 3] view with strides [2^62, 1] over a storage of 6 floats (24 bytes).
# Its highest element is 2^62 + 2, byte 2^64 + 12: in 64-bit arithmetic
# (the view check before the exact one) that wraps to 12 bytes and passed.
# The kernels' byte stride 2^62 x 4 wraps to 0 the same way, so row 1 reads
# row 0 again: bytes that exist, and the checksum is over them.
write_checkpoint(os.path.join(here, "checkpoint_hash_strides.ckpt"),
                 fuzz_seed(Tensor("FloatStorage", floats(0, 1, 2, 3, 4, 5), sizes=[2, 3], strides=[1 << 62, 1])))

# Intact: a [2, 3] view with strides [0, 1] at offset 1 (a row broadcast)
# reads elements 1 2 3 / 1 2 3 of its storage of 4. It loads, checksum and
# all (LibTorch keeps zero strides; it replaces negative ones when it builds
# the tensor, so a view from a file never has one).
write_checkpoint(os.path.join(here, "checkpoint_broadcast_view.ckpt"),
                 fuzz_seed(Tensor("FloatStorage", floats(0, 1, 2, 3), offset=1, sizes=[2, 3], strides=[0, 1])))

# The storage of 'rng' (key '2') declares 4 longs (32 bytes) but its record
# holds 4 bytes; LibTorch would fill the 32-byte storage from the 4-byte
# record. The pre-check (model/pickle_file.cpp) refuses it before LibTorch
# reads the file. Bytes past the record do not exist: the checksum takes them
# as zeros.
bad_rng = fuzz_seed(Tensor("FloatStorage", floats(0, 1, 2, 3, 4, 5), sizes=[2, 3]))
bad_rng["tensors"]["rng"] = Tensor("LongStorage", bytes(4), numel=4, sizes=[4])
write_checkpoint(os.path.join(here, "checkpoint_storage_past_record.ckpt"), bad_rng, past_record_as_zero=True)
