#!/usr/bin/python3
"""Checks an ONNX export of an nlinkrl policy (`nlinkrl export --format onnx`) numerically.

Usage: /usr/bin/python3 tests/python/check_onnx.py MODEL.onnx FORCES.csv --force-max F [--tol T]

FORCES.csv holds states and the forces nlinkrl's Eigen fast path computes for them (columns
x, phi1.., xdot, phi1dot.., force). The graph is run by the small numpy evaluator below, which
knows only the few ops such a graph uses, read from the ONNX protobuf (no ONNX runtime), on all
states at once and again in batches of 1 and 7 (the batch axis is dynamic). Fails (exit 1)
when a force differs from the fast path's by more than tol * force_max, or when the graph uses
an op the evaluator does not know. Exit 77 (skipped) when python3-onnx is missing.
"""
import argparse
import sys

try:
    import numpy as np
    import onnx
    from onnx import numpy_helper
except ImportError as e:
    print(f"check_onnx.py: skipped: needs {e.name} (python3-onnx, python3-numpy)")
    sys.exit(77)

# ONNX TensorProto element types the graphs use.
DTYPES = {1: np.float32, 11: np.float64, 7: np.int64, 6: np.int32, 9: np.bool_}


def attr(node, name, default=None):
    for a in node.attribute:
        if a.name == name:
            return onnx.helper.get_attribute_value(a)
    return default


def run_graph(model, states):
    g = model.graph
    env = {t.name: numpy_helper.to_array(t) for t in g.initializer}
    env[g.input[0].name] = states
    for n in g.node:
        x = [env[i] if i else None for i in n.input]
        op = n.op_type
        if op == "Constant":
            y = numpy_helper.to_array(attr(n, "value"))
        elif op == "Identity":
            y = x[0]
        elif op == "Cast":
            y = x[0].astype(DTYPES[attr(n, "to")])
        elif op in ("Add", "Sub", "Mul", "Div"):
            f = {"Add": np.add, "Sub": np.subtract, "Mul": np.multiply, "Div": np.divide}[op]
            if x[0].dtype != x[1].dtype:
                raise ValueError(f"{op} of {x[0].dtype} and {x[1].dtype}: ONNX requires one type")
            y = f(x[0], x[1])
        elif op == "MatMul":
            y = np.matmul(x[0], x[1])
        elif op == "Gemm":
            a = x[0].T if attr(n, "transA", 0) else x[0]
            b = x[1].T if attr(n, "transB", 0) else x[1]
            y = attr(n, "alpha", 1.0) * (a @ b)
            if len(x) > 2 and x[2] is not None:
                y = y + attr(n, "beta", 1.0) * x[2]
            y = y.astype(x[0].dtype)
        elif op == "Transpose":
            y = np.transpose(x[0], attr(n, "perm"))
        elif op == "Tanh":
            y = np.tanh(x[0])
        elif op == "Relu":
            y = np.maximum(x[0], 0).astype(x[0].dtype)
        elif op == "Clip":
            lo = x[1] if len(x) > 1 and x[1] is not None else -np.inf
            hi = x[2] if len(x) > 2 and x[2] is not None else np.inf
            y = np.minimum(np.maximum(x[0], lo), hi).astype(x[0].dtype)
        elif op == "ArgMax":
            axis, keep = attr(n, "axis", 0), attr(n, "keepdims", 1)
            if attr(n, "select_last_index", 0):
                raise ValueError("ArgMax select_last_index is not torch.argmax")
            y = np.argmax(x[0], axis=axis)  # the first of equal values, as torch.argmax
            if keep:
                y = np.expand_dims(y, axis)
            y = y.astype(np.int64)
        else:
            raise ValueError(f"op {op} is not known to this evaluator")
        env[n.output[0]] = np.asarray(y)
    return env[g.output[0].name]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("forces")
    ap.add_argument("--force-max", type=float, required=True)
    ap.add_argument("--tol", type=float, default=1e-5)
    a = ap.parse_args()
    model = onnx.load(a.model)
    onnx.checker.check_model(model, full_check=True)
    inp = model.graph.input[0]
    batch = inp.type.tensor_type.shape.dim[0]
    if not batch.dim_param:
        print(f"check_onnx.py: FAIL: the batch axis is fixed at {batch.dim_value}, not dynamic")
        sys.exit(1)
    if inp.type.tensor_type.elem_type != 11:
        print("check_onnx.py: FAIL: the input is not float64 states")
        sys.exit(1)
    data = np.loadtxt(a.forces, delimiter=",", skiprows=1, ndmin=2)
    states, want = data[:, :-1], data[:, -1]
    ops = sorted({n.op_type for n in model.graph.node})
    worst = 0.0
    for size in (len(states), 1, 7):
        got = np.concatenate([run_graph(model, states[i:i + size]).reshape(-1) for i in range(0, len(states), size)])
        if got.shape != want.shape:
            print(f"check_onnx.py: FAIL: {got.shape[0]} forces for {want.shape[0]} states")
            sys.exit(1)
        worst = max(worst, float(np.max(np.abs(got.astype(np.float64) - want))))
    print(f"check_onnx.py: {len(states)} states, ops {', '.join(ops)}: max |onnx - fast path| = {worst:.3g} N "
          f"({worst / a.force_max:.3g} of force_max)")
    if not worst <= a.tol * a.force_max:
        print(f"check_onnx.py: FAIL: above {a.tol:g} * force_max")
        sys.exit(1)


if __name__ == "__main__":
    main()
