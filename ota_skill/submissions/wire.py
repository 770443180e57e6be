"""The bytes between the evaluator and a policy process: JSON plus raw arrays, never pickle.

A message is nested dicts (string keys), lists, strings, numbers, booleans, None and arrays (numpy
or torch, numeric dtypes of `DTYPES`). `encode` writes an 8-byte header length, the JSON header
(arrays replaced by ``{"__array__": i, "dtype", "shape"}``) and the arrays' bytes; `decode` checks
every field and rebuilds the arrays as numpy, so what a policy process sends can name values but
cannot run code in the evaluator.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import torch

DTYPES = ("bool", "uint8", "uint16", "uint32", "int8", "int16", "int32", "int64", "float16", "float32", "float64")
"""Array dtypes a message may carry."""
HEADER = struct.Struct("<Q")
"""The header-length prefix."""


class WireError(ValueError):
    """A message that does not follow the layout (or carries something it may not)."""


def _to_numpy(value) -> np.ndarray:
    """A torch tensor or numpy array as a contiguous numpy array of one of `DTYPES`."""
    if torch.is_tensor(value) and str(value.dtype).removeprefix("torch.") not in DTYPES:
        raise WireError(f"array of dtype {value.dtype} cannot be sent; use one of {DTYPES}")
    array = value.detach().cpu().numpy() if torch.is_tensor(value) else np.asarray(value)
    if array.dtype.name not in DTYPES:
        raise WireError(f"array of dtype {value.dtype} cannot be sent; use one of {DTYPES}")
    return np.ascontiguousarray(array)


def encode(message) -> bytes:
    """A message as bytes."""
    buffers: list[bytes] = []

    def walk(x):
        if isinstance(x, dict):
            if not all(isinstance(k, str) for k in x):
                raise WireError("dict keys must be strings")
            return {k: walk(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [walk(v) for v in x]
        if x is None or isinstance(x, (bool, int, float, str)):
            return x
        if torch.is_tensor(x) or isinstance(x, np.ndarray):
            array = _to_numpy(x)
            buffers.append(array.tobytes())
            return {"__array__": len(buffers) - 1, "dtype": array.dtype.name, "shape": list(array.shape)}
        raise WireError(f"a {type(x).__name__} cannot be sent")

    header = json.dumps(walk(message)).encode()
    sizes = [len(b) for b in buffers]
    head = json.dumps({"body": header.decode(), "sizes": sizes}).encode()
    return HEADER.pack(len(head)) + head + b"".join(buffers)


def decode(data: bytes):
    """A message from bytes; WireError on anything malformed."""
    try:
        (n,) = HEADER.unpack_from(data)
        head = json.loads(data[HEADER.size:HEADER.size + n])
        body, sizes = json.loads(head["body"]), head["sizes"]
    except (struct.error, json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as e:
        raise WireError(f"malformed message header ({e})") from None
    if not (isinstance(sizes, list) and all(isinstance(s, int) and s >= 0 for s in sizes)):
        raise WireError("malformed array sizes")
    offsets = np.cumsum([HEADER.size + n] + sizes).tolist()
    if offsets[-1] != len(data):
        raise WireError(f"message is {len(data)} bytes, its header says {offsets[-1]}")

    def walk(x):
        if isinstance(x, list):
            return [walk(v) for v in x]
        if isinstance(x, dict) and "__array__" in x:
            i, dtype, shape = x.get("__array__"), x.get("dtype"), x.get("shape")
            if not (isinstance(i, int) and 0 <= i < len(sizes) and dtype in DTYPES and isinstance(shape, list)
                    and all(isinstance(s, int) and s >= 0 for s in shape)):
                raise WireError(f"malformed array entry {x}")
            try:
                array = np.frombuffer(data[offsets[i]:offsets[i + 1]], dtype=dtype)
            except ValueError as e:
                raise WireError(f"array {i}: {e}") from None
            if array.size != int(np.prod(shape)):
                raise WireError(f"array {i}: {array.size} values for shape {shape}")
            return array.reshape(shape).copy()
        if isinstance(x, dict):
            return {k: walk(v) for k, v in x.items()}
        return x

    return walk(body)
