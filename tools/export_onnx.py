#!/usr/bin/python3
"""An nlinkrl policy file (TorchScript + meta.json) as an ONNX model: `nlinkrl export --format onnx`.

Usage: /usr/bin/python3 tools/export_onnx.py POLICY.pt --out MODEL.onnx [--opset 13]

The graph maps states[B, 2N+2] (float64, any batch size B) to force[B, 1] (newtons), as the
policy file's forward does; it is exported with torch.onnx.export from the TorchScript module
(Debian's python3-torch), checked with onnx.checker (python3-onnx), and carries the policy's
meta.json as the metadata property "nlinkrl_meta". Writes --out directly: the nlinkrl command
passes a temporary name and renames it.
"""
import argparse
import io
import sys
import warnings


def fail(message):
    print(f"export_onnx.py: error: {message}", file=sys.stderr)
    sys.exit(2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("policy")
    ap.add_argument("--out", required=True)
    ap.add_argument("--opset", type=int, default=13)
    a = ap.parse_args()
    try:
        import torch
    except ImportError:
        fail("needs PyTorch (apt-get install python3-torch)")
    try:
        import onnx
    except ImportError:
        fail("needs ONNX (apt-get install python3-onnx)")
    files = {"meta.json": ""}
    try:
        module = torch.jit.load(a.policy, _extra_files=files, map_location="cpu")
    except Exception as e:  # noqa: BLE001 - a corrupt file: one line
        fail(f"cannot load {a.policy}: {str(e).splitlines()[0] if str(e) else type(e).__name__}")
    module.eval()
    meta = files["meta.json"]
    meta = meta.decode() if isinstance(meta, bytes) else meta
    import json

    try:
        links = int(json.loads(meta)["links"])
    except (ValueError, KeyError, TypeError):
        fail(f"{a.policy} has no nlinkrl meta.json")
    dim = 2 * links + 2
    example = torch.zeros(2, dim, dtype=torch.float64)
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            torch.onnx.export(module, (example,), buf, input_names=["states"], output_names=["force"],
                              dynamic_axes={"states": {0: "batch"}, "force": {0: "batch"}},
                              opset_version=a.opset)
        except Exception as e:  # noqa: BLE001
            fail(f"torch.onnx.export failed: {str(e).splitlines()[0] if str(e) else type(e).__name__}")
    model = onnx.load_model_from_string(buf.getvalue())
    entry = model.metadata_props.add()
    entry.key, entry.value = "nlinkrl_meta", meta
    model.producer_name = "nlinkrl"
    try:
        onnx.checker.check_model(model, full_check=True)
    except Exception as e:  # noqa: BLE001
        fail(f"onnx.checker rejects the exported model: {str(e).splitlines()[0]}")
    data = model.SerializeToString()
    try:
        with open(a.out, "wb") as fh:
            fh.write(data)
    except OSError as e:
        fail(f"cannot write {a.out}: {e.strerror}")
    ops = sorted({n.op_type for n in model.graph.node})
    print(f"{a.policy} -> {a.out}: ONNX opset {a.opset}, {len(model.graph.node)} nodes ({', '.join(ops)}), "
          f"states[batch, {dim}] -> force[batch, 1], {len(data)} bytes; onnx.checker passed")


if __name__ == "__main__":
    main()
