"""Saved learner states are data, never code: reading one seed's state from an npz file.

A run folder may have been edited by anyone, so a saved agent is read as untrusted input:

- never unpickled: every array is read with ``allow_pickle=False``, and an object array
  (pickled Python objects) is refused before its data is touched;
- checked against what the learner holds (its template: the arrays of one seed) *from the
  array headers*, before any data is read: the same keys (none missing, none extra), the
  same shape, a dtype of the same kind (a float array may hold integers; booleans and
  integers stay what they are), so a file declaring a huge array allocates nothing;
- finite: a float array with NaN or inf (a diverged seed, or a damaged file) is refused, so
  that it is never averaged into results;
- any damage (not a zip, truncated, a bad CRC, a bad header) is one line naming the file.

Every refusal is a :class:`~hebbrun.core.config.ConfigError` (bad input, exit code 2).
"""

from __future__ import annotations

import io
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from hebbrun.core.config import ConfigError

#: what a damaged zip or npy member raises while being read
_DAMAGE = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, ValueError,
           OSError, KeyError, NotImplementedError, RuntimeError)


def _kind_fits(saved: np.dtype, needed: np.dtype) -> bool:
    """A saved array's dtype can stand for the learner's (bool as bool, integers as
    integers, floats as floats or integers)."""
    if needed.kind == "b":
        return saved.kind == "b"
    if needed.kind in "iu":
        return saved.kind in "iu"
    if needed.kind in "fc":
        return saved.kind in "iuf" or (needed.kind == "c" and saved.kind == "c")
    return saved == needed


def _first_line(err: BaseException) -> str:
    text = str(err).splitlines()[0] if str(err) else ""
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _read_member(archive: zipfile.ZipFile, key: str, needed: np.ndarray,
                 source: str) -> np.ndarray:
    """Array ``key`` of an npz archive, its header checked against ``needed`` first."""
    with archive.open(f"{key}.npy") as handle:
        version = np.lib.format.read_magic(handle)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(handle)
        else:
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(handle)
        if dtype.hasobject:
            raise ConfigError(f"{source}: {key} is an object array (pickled Python objects); "
                              "a saved agent holds plain numbers only")
        if tuple(shape) != needed.shape:
            raise ConfigError(f"{source}: {key} has shape {tuple(shape)}, this agent needs "
                              f"{needed.shape}")
        if not _kind_fits(dtype, needed.dtype):
            raise ConfigError(f"{source}: {key} has dtype {dtype}, this agent needs "
                              f"{needed.dtype}")
        count = int(np.prod(shape, dtype=np.int64))
        data = handle.read(count * dtype.itemsize)
        if len(data) != count * dtype.itemsize:
            raise ConfigError(f"{source}: {key} is truncated ({len(data)} of "
                              f"{count * dtype.itemsize} bytes)")
    array = np.frombuffer(data, dtype=dtype)
    array = array.reshape(shape[::-1]).T if fortran else array.reshape(shape)
    return np.array(array, dtype=needed.dtype)


def read_state(data: bytes, template: Mapping[str, np.ndarray],
               source: str | Path) -> dict[str, np.ndarray]:
    """One seed's state from the bytes of an npz file, checked against ``template``.

    Args:
        data: the file's content.
        template: the learner's arrays of one seed (key -> array of the needed shape and
            dtype; its values are not used).
        source: the file, for messages.

    Returns:
        key -> array (a copy, of the template's dtype).

    Raises:
        ConfigError: one line naming ``source``: not an npz, damaged, object arrays, keys,
            shapes or dtypes that differ from the template, non-finite floats.
    """
    source = str(source)
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except _DAMAGE as err:
        raise ConfigError(f"{source}: not a readable saved agent (an npz file): "
                          f"{_first_line(err)}") from None
    with archive:
        names = archive.namelist()
        keys = [name[:-4] for name in names if name.endswith(".npy")]
        others = sorted(set(names) - {f"{key}.npy" for key in keys})
        if others:
            raise ConfigError(f"{source}: not a saved agent (an npz file holds .npy arrays "
                              f"only; it has {', '.join(others[:3])})")
        missing = sorted(set(template) - set(keys))
        if missing:
            raise ConfigError(f"{source}: no {', '.join(missing)} in the saved agent")
        extra = sorted(set(keys) - set(template))
        if extra:
            raise ConfigError(f"{source}: unexpected {', '.join(extra)} in the saved agent "
                              f"(this agent saves {', '.join(sorted(template))})")
        state = {}
        for key, needed in template.items():
            needed = np.asarray(needed)
            try:
                array = _read_member(archive, key, needed, source)
            except ConfigError:
                raise
            except _DAMAGE as err:
                raise ConfigError(f"{source}: {key} is damaged ({_first_line(err)})") from None
            if array.dtype.kind in "fc" and not np.isfinite(array).all():
                raise ConfigError(f"{source}: {key} has non-finite values (NaN or inf: a "
                                  "diverged seed or a damaged file); a saved agent is never "
                                  "driven or averaged with them")
            state[key] = array
    return state


def read_state_file(path: str | Path, template: Mapping[str, np.ndarray]
                    ) -> dict[str, np.ndarray]:
    """:func:`read_state` of a file (ConfigError naming it when it cannot be read)."""
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read the saved agent "
                          f"({err.strerror or _first_line(err)})") from None
    return read_state(data, template, path)


def write_state(state: Mapping[str, np.ndarray]) -> bytes:
    """The bytes of an npz file of one seed's arrays (what :func:`read_state` reads)."""
    buffer = io.BytesIO()
    np.savez(buffer, **{key: np.asarray(value) for key, value in state.items()})
    return buffer.getvalue()
