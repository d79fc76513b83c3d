"""Reading a ``weights.pt`` (a ``state_dict`` written by ``torch.save``) into numpy arrays, without torch.

``torch.save`` writes a zip archive: ``<name>/data.pkl`` (a pickle of the dictionary, each tensor a call of
``torch._utils._rebuild_tensor_v2`` on a storage named by a persistent id), ``<name>/data/<key>`` (each storage's
raw bytes) and ``<name>/byteorder``. :func:`read_state_dict` unpickles ``data.pkl`` with an unpickler that
resolves only the few names such a file holds (plain containers, the tensor rebuild functions and the storage
types) and refuses every other one, as ``torch.load(weights_only=True)`` does: reading weights never runs code from
the file. Tensor views are checked against their storage's size before numpy sees them.

Anything else (the legacy non-zip format, big-endian or bfloat16 data, foreign objects) raises
:class:`WeightsFormatError`; :mod:`core.learn.infer` then loads the folder with torch, which accepts or rejects it
with its usual message.
"""

from __future__ import annotations

import collections
import pickle
import zipfile
from pathlib import Path

import numpy as np

STORAGE_DTYPES = {
    "FloatStorage": np.float32, "DoubleStorage": np.float64, "HalfStorage": np.float16,
    "LongStorage": np.int64, "IntStorage": np.int32, "ShortStorage": np.int16, "CharStorage": np.int8,
    "ByteStorage": np.uint8, "BoolStorage": np.bool_,
}
"""torch's storage type names (as pickled) and the numpy dtype of their bytes."""


class WeightsFormatError(ValueError):
    """A weights file this reader does not handle (not necessarily a damaged one: torch may still read it)."""


class _StorageType:
    def __init__(self, name: str):
        self.dtype = np.dtype(STORAGE_DTYPES[name])


def _rebuild_tensor_v2(storage, storage_offset, size, stride, requires_grad=False, backward_hooks=None,
                       metadata=None):
    return _view(storage, storage_offset, size, stride)


def _rebuild_parameter(data, requires_grad=False, backward_hooks=None):
    return data


_GLOBALS = {
    ("collections", "OrderedDict"): collections.OrderedDict,
    ("torch._utils", "_rebuild_tensor_v2"): _rebuild_tensor_v2,
    ("torch._utils", "_rebuild_parameter"): _rebuild_parameter,
}


def _view(storage: np.ndarray, offset, size, stride) -> np.ndarray:
    """The tensor ``storage[offset :]`` viewed with ``size`` and ``stride`` (in elements), as a fresh array."""
    try:
        offset, size, stride = int(offset), tuple(int(s) for s in size), tuple(int(s) for s in stride)
    except (TypeError, ValueError):
        raise WeightsFormatError("a tensor's offset, size or stride is not a tuple of integers") from None
    if len(size) != len(stride) or offset < 0 or any(s < 0 for s in size + stride):
        raise WeightsFormatError(f"bad tensor layout (offset {offset}, size {size}, stride {stride})")
    if 0 in size:
        return np.zeros(size, dtype=storage.dtype)
    last = offset + sum((n - 1) * s for n, s in zip(size, stride))
    if last >= storage.size:
        raise WeightsFormatError(f"a tensor reaches element {last} of a storage of {storage.size}")
    item = storage.dtype.itemsize
    view = np.lib.stride_tricks.as_strided(storage[offset:], shape=size, strides=tuple(s * item for s in stride),
                                           writeable=False)
    return np.array(view, copy=True)


class _Unpickler(pickle.Unpickler):
    def __init__(self, fh, archive: zipfile.ZipFile, prefix: str):
        super().__init__(fh)
        self._archive, self._prefix, self._storages = archive, prefix, {}

    def find_class(self, module: str, name: str):
        if module == "torch" and name in STORAGE_DTYPES:
            return _StorageType(name)
        try:
            return _GLOBALS[(module, name)]
        except KeyError:
            raise pickle.UnpicklingError(f"refusing {module}.{name}: not part of a tensor dictionary") from None

    def persistent_load(self, pid):
        if not (isinstance(pid, tuple) and len(pid) == 5 and pid[0] == "storage"
                and isinstance(pid[1], _StorageType)):
            raise pickle.UnpicklingError(f"unexpected persistent id {pid!r:.80}")
        _, kind, key, _location, numel = pid
        key = str(key)
        if key not in self._storages:
            try:
                raw = self._archive.read(f"{self._prefix}data/{key}")
            except KeyError:
                raise WeightsFormatError(f"storage {key} is missing from the archive") from None
            if len(raw) != int(numel) * kind.dtype.itemsize:
                raise WeightsFormatError(f"storage {key} holds {len(raw)} bytes, expected {numel} elements "
                                         f"of {kind.dtype}")
            self._storages[key] = np.frombuffer(raw, dtype=kind.dtype.newbyteorder("<"))
        storage = self._storages[key]
        if storage.dtype != kind.dtype.newbyteorder("<"):
            raise WeightsFormatError(f"storage {key} is read as two different types")
        return storage


def _prefix(archive: zipfile.ZipFile) -> str:
    pickles = [n for n in archive.namelist() if n.endswith("/data.pkl") and n.count("/") == 1]
    if len(pickles) != 1:
        raise WeightsFormatError("not a torch.save archive (no single <name>/data.pkl)")
    prefix = pickles[0][: -len("data.pkl")]
    try:
        order = archive.read(f"{prefix}byteorder").decode("ascii").strip()
    except KeyError:
        order = "little"
    if order != "little":
        raise WeightsFormatError(f"byte order {order!r} is not supported")
    return prefix


def read_state_dict(path: str | Path) -> dict[str, np.ndarray]:
    """The ``{name: array}`` dictionary saved in the torch zip file ``path``.

    Raises :class:`WeightsFormatError` for a file this reader does not handle and :class:`OSError` when it cannot
    be read.
    """
    try:
        archive = zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        raise WeightsFormatError(f"{path}: not a zip archive (legacy torch format?)") from None
    with archive:
        prefix = _prefix(archive)
        try:
            with archive.open(f"{prefix}data.pkl") as fh:
                state = _Unpickler(fh, archive, prefix).load()
        except (pickle.UnpicklingError, EOFError, AttributeError, TypeError, ValueError, IndexError,
                KeyError, zipfile.BadZipFile) as exc:
            if isinstance(exc, WeightsFormatError):
                raise
            raise WeightsFormatError(f"{path}: {type(exc).__name__}: {exc}") from None
    if not isinstance(state, dict) or not all(isinstance(k, str) and isinstance(v, np.ndarray)
                                              for k, v in state.items()):
        raise WeightsFormatError(f"{path}: expected a dictionary of tensors")
    return dict(state)
