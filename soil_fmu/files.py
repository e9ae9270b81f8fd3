"""Writing output files without ever leaving a half-written or truncated one."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from ssi_kernel import sigint


def _umask() -> int:
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file beside it and an atomic rename
    (:func:`replacing`), so that ``path`` holds either its old content or the complete
    new one, with the permissions of any other new file.  Missing folders are created."""
    with replacing(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def named(exc: OSError, path) -> OSError:
    """``exc`` with ``path`` as its file name where it has none or names a temporary
    file (a zip archive's write on a full disk names no file): the error a user sees
    says which output it concerns."""
    name = exc.filename
    if name is None or Path(str(name)).name.endswith(".tmp"):
        return type(exc)(exc.errno, exc.strerror or str(exc), str(path))
    return exc


@contextlib.contextmanager
def replacing(path):
    """``with replacing(path) as tmp:`` write ``tmp`` (a file name beside ``path``); on
    leaving the block ``tmp`` replaces ``path`` atomically, or is removed if the block
    raised, so ``path`` holds either its old content or the complete new one.  An
    ``OSError`` (disk full, permissions) names ``path``.  Missing folders are created."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise named(exc, path) from exc
    os.close(fd)
    tmp = Path(name)
    try:
        # mkstemp creates the file 0600; give it the mode of any other new file (0666
        # less the umask, 0644 under umask 022)
        os.chmod(tmp, 0o666 & ~_umask())
        yield tmp
        sigint.check()  # a Ctrl-C that a library swallowed: no output after it
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise named(exc, path) from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
