"""A safe exit for processes that loaded a Python-backend (pythonfmu) FMU binary.

pythonfmu 0.7's binary keeps its interpreter state in a namespace-scope
``std::shared_ptr`` and resets it in a destructor function of the library
(``finalizePythonInterpreter``, called from ``__attribute__((destructor))``).  At process
exit the C runtime first destroys the shared pointer (``__run_exit_handlers``, which frees
the state) and only then runs the library's destructor (``_dl_fini``), which resets the
already destroyed pointer again: a read and a write of freed memory (valgrind: "Invalid
read of size 4" in ``finalizePythonInterpreter``; glibc, now and then, "corrupted
double-linked list" after a test session).  The library cannot be unloaded earlier (its
C++ unique symbols make it stay).

The fix here: when the process's Python interpreter exits (``atexit``, while everything
is alive), call each loaded binary's own ``finalizePythonInterpreter`` once.  It resets
the pointer properly (the state's worker thread ended long ago: Python was running when
the FMU came), so the runtime's later destruction and the destructor's reset both meet an
empty pointer.  The function is a local symbol of the binary; its address is read from the
binary's ELF symbol table and the library's load address.  A binary without that symbol
(another pythonfmu) is left alone.  Linux only.
"""

from __future__ import annotations

import atexit
import ctypes
import struct
import sys
from pathlib import Path

SYMBOL = b"finalizePythonInterpreter"
_finalizers: list = []  # (name, ctypes function) per loaded binary
_registered = False


def local_function_offset(path, name: bytes = SYMBOL) -> int | None:
    """The offset of the function ``name`` in the ELF64 shared library ``path`` (its
    ``.symtab`` entry's value), or None if the file has no such symbol."""
    data = Path(path).read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:  # ELF64, little endian
        return None
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
                for i in range(shnum)]
    for sh_type, offset, size, link in ((s[1], s[4], s[5], s[6]) for s in sections):
        if sh_type != 2:  # SHT_SYMTAB
            continue
        strtab = sections[link][4]
        for k in range(size // 24):
            st_name, st_info, _, _, st_value, _ = struct.unpack_from("<IBBHQQ", data,
                                                                     offset + 24 * k)
            if st_info & 0xF == 2 and st_value:  # STT_FUNC, defined
                end = data.index(b"\0", strtab + st_name)
                if data[strtab + st_name:end] == name:
                    return st_value
    return None


class _DlInfo(ctypes.Structure):
    _fields_ = [("dli_fname", ctypes.c_char_p), ("dli_fbase", ctypes.c_void_p),
                ("dli_sname", ctypes.c_char_p), ("dli_saddr", ctypes.c_void_p)]


def register(library: ctypes.CDLL, path) -> bool:
    """Call ``library``'s ``finalizePythonInterpreter`` when the interpreter exits (once
    per binary).  ``path`` is the binary's file (read now: the unzipped FMU may be gone
    at exit).  Returns whether the function was found."""
    global _registered
    if not sys.platform.startswith("linux"):
        return False
    if any(name == str(path) for name, _ in _finalizers):
        return True
    offset = local_function_offset(path)
    if offset is None:
        return False
    info = _DlInfo()
    libdl = ctypes.CDLL(None)
    anchor = ctypes.cast(library.fmi2Instantiate, ctypes.c_void_p)
    if not libdl.dladdr(anchor, ctypes.byref(info)) or not info.dli_fbase:
        return False
    fn = ctypes.CFUNCTYPE(None)(info.dli_fbase + offset)
    _finalizers.append((str(path), fn))
    if not _registered:
        atexit.register(finalize_all)
        _registered = True
    return True


def finalize_all() -> None:
    """Reset every registered binary's interpreter state now (idempotent; see the
    module docstring)."""
    while _finalizers:
        _, fn = _finalizers.pop()
        fn()
