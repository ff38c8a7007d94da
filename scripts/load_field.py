#!/usr/bin/env python3
"""Evaluate an svrf field checkpoint with numpy alone (not part of the tests).

Needs `pip install numpy safetensors`. Reads DIR/checkpoint.safetensors of
`svrf fit` (format svrf-fit-1): the tensors are named in the metadata key
`layout` (docs/design/checkpoint.md has the table), every weight is (in, out) and a
layer is act(x @ W + b). Prints sigma and rgb at the points
`cargo run --release -p nerf --example query_field -- DIR` prints, so the two
can be compared.

    python3 scripts/load_field.py out/fit
"""
import json
import sys

import numpy as np
from safetensors import safe_open

POINTS = np.array([[0.0, 0.0, 0.0], [0.1, 0.05, -0.2], [0.3, -0.1, 0.1], [-0.2, 0.1, 0.05]], dtype=np.float32)
ACT = {
    "relu": lambda x: np.maximum(x, 0.0),
    "softplus": lambda x: np.logaddexp(0.0, x),
    "sigmoid": lambda x: 1.0 / (1.0 + np.exp(-x)),
    "identity": lambda x: x,
}


def gamma(p, levels):
    """concat(p, sin(2^k p) for k < L, cos(2^k p) for k < L)."""
    scaled = [p * (2.0**k) for k in range(levels)]
    return np.concatenate([p] + [np.sin(s) for s in scaled] + [np.cos(s) for s in scaled], axis=1)


def dense(t, layer, x):
    return ACT[layer["act"]](x @ t[layer["w"]] + t[layer["b"]])


def field(t, net, x, d):
    """sigma (N,) and rgb (N, 3) of one network at points x seen along unit directions d."""
    gx = gamma(x, net["l_xyz"])
    h = gx
    for i, layer in enumerate(net["trunk"]):
        if net["skip_before"] == i:
            h = np.concatenate([h, gx], axis=1)
        h = dense(t, layer, h)
    sigma = dense(t, net["sigma"], h)[:, 0]
    rgb = net["rgb"]
    if "view" in rgb:
        b = dense(t, rgb["bottleneck"], h)
        v = dense(t, rgb["view"], np.concatenate([b, gamma(d, net["l_dir"])], axis=1))
        return sigma, dense(t, rgb["out"], v)
    return sigma, dense(t, rgb["out"], h)


def main():
    path = sys.argv[1].rstrip("/") + "/checkpoint.safetensors"
    with safe_open(path, framework="np") as f:
        meta = f.metadata()
        tensors = {k: f.get_tensor(k) for k in f.keys() if k.startswith("param/")}
    layout = json.loads(meta["layout"])
    net = layout["networks"][layout["renders_with"]]
    dirs = np.tile(np.array([[0.0, 0.0, -1.0]], dtype=np.float32), (len(POINTS), 1))
    # World points into the field's frame, (x - centre) * 0.6 / radius (the identity for our scenes).
    bound = json.loads(meta["config"]).get("model", {}).get("bound", {"centre": [0.0, 0.0, 0.0], "radius": 0.6})
    x = (POINTS - np.array(bound["centre"], dtype=np.float32)) * np.float32(0.6 / bound["radius"])
    sigma, rgb = field(tensors, net, x, dirs)
    for p, s, c in zip(POINTS, sigma, rgb):
        print(f"x = {[round(float(v), 4) for v in p]}: sigma {s:.6f}, rgb [{c[0]:.6f}, {c[1]:.6f}, {c[2]:.6f}]")


if __name__ == "__main__":
    main()
