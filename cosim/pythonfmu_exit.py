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

The fix here: when the Python interpreter exits (``atexit``, while everything is alive),
call the ``finalizePythonInterpreter`` of every copy of that library the process has
loaded — whoever loaded it (our master, fmpy's ``simulate_ssp``, a test).  It resets the
pointer properly (the state's worker thread ended long ago: Python was running when the
FMU came), so the runtime's later destruction and the destructor's own reset meet an
empty pointer.  A pythonfmu FMU's binary is a copy of pythonfmu's
``libpythonfmu-export.so``: the loaded objects (``dl_iterate_phdr``) are matched by their
GNU build id, read from memory, against that file's; the function's offset is read from
the file's ELF symbol table (it is a local symbol).  An FMU built by another pythonfmu
(another build id) is left alone.  Linux, ELF64 only; :func:`install` is idempotent and
costs nothing until the interpreter exits.
"""

from __future__ import annotations

import atexit
import ctypes
import struct
import sys
from pathlib import Path

SYMBOL = b"finalizePythonInterpreter"
_installed = False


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


def _build_id(notes: bytes) -> bytes | None:
    """The NT_GNU_BUILD_ID descriptor in a block of ELF notes."""
    k = 0
    while k + 12 <= len(notes):
        namesz, descsz, kind = struct.unpack_from("<III", notes, k)
        name_end = k + 12 + ((namesz + 3) & ~3)
        desc = notes[name_end:name_end + descsz]
        if kind == 3 and notes[k + 12:k + 12 + namesz].rstrip(b"\0") == b"GNU":
            return bytes(desc)
        k = name_end + ((descsz + 3) & ~3)
    return None


def file_build_id(path) -> bytes | None:
    """The GNU build id of the ELF64 file ``path`` (its PT_NOTE segments)."""
    data = Path(path).read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 2:
        return None
    phoff, = struct.unpack_from("<Q", data, 0x20)
    phentsize, phnum = struct.unpack_from("<HH", data, 0x36)
    for i in range(phnum):
        p_type, _, p_offset, _, _, p_filesz, _, _ = struct.unpack_from(
            "<IIQQQQQQ", data, phoff + i * phentsize)
        if p_type == 4:  # PT_NOTE
            found = _build_id(data[p_offset:p_offset + p_filesz])
            if found:
                return found
    return None


class _Phdr(ctypes.Structure):
    _fields_ = [("p_type", ctypes.c_uint32), ("p_flags", ctypes.c_uint32),
                ("p_offset", ctypes.c_uint64), ("p_vaddr", ctypes.c_uint64),
                ("p_paddr", ctypes.c_uint64), ("p_filesz", ctypes.c_uint64),
                ("p_memsz", ctypes.c_uint64), ("p_align", ctypes.c_uint64)]


class _PhdrInfo(ctypes.Structure):
    _fields_ = [("dlpi_addr", ctypes.c_uint64), ("dlpi_name", ctypes.c_char_p),
                ("dlpi_phdr", ctypes.POINTER(_Phdr)), ("dlpi_phnum", ctypes.c_uint16)]


def loaded_with_build_id(build_id: bytes) -> list[int]:
    """The load addresses of the objects in this process whose GNU build id (read from
    their note segments in memory) is ``build_id``."""
    found = []
    callback_type = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(_PhdrInfo), ctypes.c_size_t,
                                     ctypes.c_void_p)

    def visit(info, size, data):
        i = info.contents
        for k in range(i.dlpi_phnum):
            ph = i.dlpi_phdr[k]
            if ph.p_type == 4 and ph.p_filesz:
                notes = ctypes.string_at(i.dlpi_addr + ph.p_vaddr, ph.p_filesz)
                if _build_id(notes) == build_id:
                    found.append(i.dlpi_addr)
                    break
        return 0
    ctypes.CDLL(None).dl_iterate_phdr(callback_type(visit), None)
    return found


def pythonfmu_library() -> Path | None:
    """pythonfmu's ``libpythonfmu-export.so`` for this platform, if installed (found
    without importing pythonfmu: a pythonfmu FMU puts its own copy of the Python package,
    without the binaries, first on ``sys.path`` once it runs)."""
    import importlib.util

    try:
        spec = importlib.util.find_spec("pythonfmu")
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin:
        return None
    lib = Path(spec.origin).parent / "resources" / "binaries" / "linux64" / \
        "libpythonfmu-export.so"
    return lib if lib.exists() else None


def finalize_loaded(lib=None) -> int:
    """Call ``finalizePythonInterpreter`` of every loaded copy of pythonfmu's library
    ``lib`` (default :func:`pythonfmu_library`); returns how many (see the module
    docstring)."""
    lib = lib or pythonfmu_library()
    if lib is None:
        return 0
    build_id, offset = file_build_id(lib), local_function_offset(lib)
    if not build_id or offset is None:
        return 0
    bases = loaded_with_build_id(build_id)
    for base in bases:
        ctypes.CFUNCTYPE(None)(base + offset)()
    return len(bases)


def install() -> None:
    """Run :func:`finalize_loaded` when the interpreter exits (once per process)."""
    global _installed
    if _installed or not sys.platform.startswith("linux"):
        return
    lib = pythonfmu_library()  # now, while sys.path is the process's own
    if lib is not None:
        atexit.register(finalize_loaded, lib)
    _installed = True
