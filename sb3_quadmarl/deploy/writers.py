"""Write a :class:`~sb3_quadmarl.deploy.actors.PhysicalActor` as TorchScript or ONNX, and run an export back."""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any, Callable

import numpy as np

from sb3_quadmarl.deploy.actors import ExportError, PhysicalActor
from sb3_quadmarl.deploy.manifest import MANIFEST

SUFFIX = {"torchscript": ".pt", "onnx": ".onnx"}
FORMATS = tuple(SUFFIX)
EMBEDDED_MANIFEST = "manifest.json"  # TorchScript extra file / ONNX metadata key


def onnx_available() -> bool:
    """Whether the ``export`` extra (onnx, onnxscript for torch's exporter) is installed."""
    try:
        import onnx  # noqa: F401
        import onnxscript  # noqa: F401
    except ImportError:
        return False
    return True


def write_onnx(actor: PhysicalActor, obs_dim: int, path: Path, manifest_text: str) -> int:
    """Export ``actor`` (input size ``obs_dim``, a dynamic batch axis) to ``path`` with ``manifest_text``
    as metadata; returns the ONNX opset used."""
    if not onnx_available():
        raise ExportError('ONNX export needs the export extra: pip install -e ".[export]" (onnx, onnxscript, onnxruntime)')
    import onnx
    import torch

    example = torch.zeros(1, obs_dim)
    batch = torch.export.Dim("batch", min=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        program = torch.onnx.export(actor, (example,), dynamo=True, input_names=["obs"], output_names=["action"],
                                    dynamic_shapes=({0: batch},), verbose=False)
    proto = program.model_proto
    proto.metadata_props.add(key=EMBEDDED_MANIFEST, value=manifest_text)
    onnx.checker.check_model(proto)
    onnx.save(proto, str(path))
    return max(op.version for op in proto.opset_import if op.domain in ("", "ai.onnx"))


def write_actor(actor: PhysicalActor, obs_dim: int, fmt: str, path: Path, manifest_text: str) -> dict[str, Any]:
    """Write ``actor`` in ``fmt``; returns format details for the manifest.

    :param actor: the module. :param obs_dim: its observation size. :param fmt: a :data:`FORMATS` entry.
    :param path: the file to write. :param manifest_text: the manifest to embed.
    """
    if fmt not in FORMATS:
        raise ExportError(f"unknown format {fmt!r}; available: {list(FORMATS)}")
    if fmt == "onnx":
        return {"opset": write_onnx(actor, obs_dim, path, manifest_text)}
    import torch

    with warnings.catch_warnings():  # torch 2.13 warns that torch.jit is deprecated; the files still load
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.jit.save(torch.jit.script(actor), str(path), _extra_files={EMBEDDED_MANIFEST: manifest_text})
    return {}


def _one_or_batch(run: Callable[[np.ndarray], np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    """``run`` on (B, obs_dim) float32, also taking one observation (obs_dim,)."""
    def call(obs: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(obs, dtype=np.float32)
        return run(x[None])[0] if x.ndim == 1 else run(x)

    return call


def torchscript_runner(path: Path, threads: int | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """A function (B, obs_dim) or (obs_dim,) float32 -> physical action from the ``.pt`` file ``path``
    (``threads``: torch's intra-op threads, process-wide)."""
    import torch

    if threads is not None:
        torch.set_num_threads(threads)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        module = torch.jit.load(str(path)).eval()

    def run(x: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return module(torch.from_numpy(x)).numpy()

    return _one_or_batch(run)


def onnx_runner(path: Path, threads: int | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """A function (B, obs_dim) or (obs_dim,) float32 -> physical action from the ``.onnx`` file ``path``
    run by ONNX Runtime with ``threads`` intra- and inter-op threads."""
    try:
        import onnxruntime as ort
    except ImportError as exc:
        raise ExportError('running an ONNX export needs onnxruntime: pip install -e ".[export]"') from exc
    options = ort.SessionOptions()
    if threads is not None:
        options.intra_op_num_threads = options.inter_op_num_threads = threads
    session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    return _one_or_batch(lambda x: session.run(None, {"obs": x})[0])


def load_export(folder: Path, threads: int | None = None) -> tuple[dict[str, Any], dict[str, Callable[[np.ndarray], np.ndarray]]]:
    """An export's manifest and a runner per agent, by agent name (joint-action order).

    :param folder: the export's output folder. :param threads: threads per runner.
    :raises ExportError: for a folder without a readable manifest or without the files it names.
    """
    folder = Path(folder)
    path = folder / MANIFEST
    if not folder.is_dir():
        raise ExportError(f"{folder} {'is not a folder' if folder.exists() else 'does not exist'}; an export is the folder python -m sb3_quadmarl.export writes")
    if not path.is_file():
        raise ExportError(f"{folder} is not an export folder: it has no {MANIFEST} (python -m sb3_quadmarl.export writes one)")
    try:
        manifest = json.loads(path.read_text())
        make = {"torchscript": torchscript_runner, "onnx": onnx_runner}[manifest["format"]]
        files = {agent["name"]: folder / agent["file"] for agent in manifest["agents"]}
    except (ValueError, KeyError, TypeError) as exc:
        raise ExportError(f"{path} is not an export manifest ({type(exc).__name__}: {exc})") from exc
    missing = [str(f) for f in files.values() if not f.is_file()]
    if missing:
        raise ExportError(f"{folder} is an incomplete export: {missing} named in its manifest are missing")
    runners = {}
    for name, file in files.items():
        try:
            runners[name] = make(file, threads)
        except Exception as exc:  # noqa: BLE001 - torch and onnxruntime raise their own kinds; name the file
            raise ExportError(f"cannot load {file} as {manifest['format']}: {type(exc).__name__}: {str(exc).strip().splitlines()[0]}") from exc
    return manifest, runners
