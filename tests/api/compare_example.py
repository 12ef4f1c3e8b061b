"""The example consumer's lines (examples/cpp/detect_track.cpp) against the
command line's files on the same images (tests/api/make_fixture.sh):
  compare_example.py OBJECTS.txt detections.jsonl TRACKS.txt tracks.jsonl
Objects must equal detections.jsonl's and tracks tracks.jsonl's, number for
number: the same 32-bit floats (printed with 9 significant digits, or as the
double they convert to)."""
import collections
import json
import struct
import sys


def f32(x):
    return None if x is None else struct.unpack("f", struct.pack("f", x))[0]


def read_lines(path, kind):
    with open(path) as f:
        return [line.split() for line in f if line.startswith(kind + " ")]


def number(text):
    return None if text == "-" else f32(float(text))


def compare_objects(example, jsonl):
    cli = collections.defaultdict(list)
    with open(jsonl) as f:
        for line in f:
            if line.strip():
                d = json.loads(line)
                cli[d["image"]].append((d["class"], d["name"], *[f32(x) for x in [d["score"], *d["bbox"]]],
                                        f32(d.get("distance"))))
    mine = collections.defaultdict(list)
    for w in example:
        mine[w[1]].append((int(w[2]), w[3], *[number(x) for x in w[4:9]], number(w[9])))
    if mine != cli:
        for key in sorted(set(mine) | set(cli)):
            if mine.get(key) != cli.get(key):
                sys.exit(f"objects of {key} differ:\n example {mine.get(key)}\n omnidist detect {cli.get(key)}")
    return sum(len(v) for v in cli.values())


def compare_tracks(example, jsonl):
    cli = []
    with open(jsonl) as f:
        for line in f:
            if line.strip():
                d = json.loads(line)
                for t in d["tracks"]:
                    cli.append((d["frame"] - 1, t["id"], t["class"], *[f32(x) for x in [t["score"], *t["box"]]],
                                f32(t.get("distance")), f32(t.get("range_rate", 0.0))))
    mine = [(int(w[1]), int(w[2]), int(w[3]), *[number(x) for x in w[4:9]], number(w[9]), number(w[10]))
            for w in example]
    if mine != cli:
        for a, b in zip(mine + [None] * len(cli), cli + [None] * len(mine)):
            if a != b:
                sys.exit(f"tracks differ:\n example {a}\n omnidist track {b}")
    return len(cli)


def main():
    objects, detections, tracks, tracks_jsonl = sys.argv[1:5]
    n = compare_objects(read_lines(objects, "object"), detections)
    m = compare_tracks(read_lines(tracks, "track"), tracks_jsonl)
    if n == 0 or m == 0:
        sys.exit(f"nothing compared: {n} objects, {m} track rows")
    print(f"the example's {n} objects and {m} track rows equal the command line's")


main()
