"""The variables of the two FMUs, defined once: one table per FMU.

Each FMU's variables come in **blocks**, in value-reference order; a block's size is a
polynomial in the number of ports ``n`` and of soil states ``nx`` (``size = (c, a, b, d)``
means ``c + a n + b n^2 + d nx``).  From these tables

* ``cosim.nativebuild`` writes the modelDescription of the native FMUs (names,
  causality, variability, descriptions, in this order: the value references) and the C
  header each C model includes (``soil_fmu/native/soil_config.h``,
  ``rotor_fmu/native/platform_config.h``: an enum of the blocks and their sizes, from
  which the model computes its value-reference offsets; :func:`c_header`; a test checks
  the headers are what the tables give);
* the Python FMUs (pythonfmu) declare the blocks marked ``python`` with the same names and
  descriptions.

Names: ``{p}`` is the port (``w``, ``ux`` ...), ``{i}, {j}`` the 1-based row and column of
an n x n matrix entry (``{pi}, {pj}`` their ports), ``{r}, {c}`` those of a 3n x 3n one,
``{k}`` the 1-based index of a state, ``{name}`` the block's own list of names.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .rigid_platform import PLATFORM6_PARAMETERS


@dataclass(frozen=True)
class Block:
    """A run of variables of one kind.

    Attributes
    ----------
    key : str
        The block's C name (``SOIL_<KEY>`` / ``PLATFORM_<KEY>`` in the header's enum).
    size : tuple of int
        ``(c, a, b, d)``: ``c + a n + b n^2 + d nx`` variables.
    name : str
        Name pattern (module docstring).
    causality, variability : str
        FMI 2.0 attributes.
    description : str
        Description pattern.
    kind : str
        What the variable is to the builders: input, output, state_output, parameter,
        calculated, state, derivative.
    type : str
        ``Real`` or ``Integer``.
    python : bool
        Also a variable of the Python FMU (which has no model-exchange states).
    names : tuple of str
        The names of a block of named scalars (``{name}``).
    extra : dict
        ``initial``, ``start`` (a number or ``"parameter"``: the builder's value) and
        ``derivative`` (the pattern of the state it is the derivative of).
    """

    key: str
    size: tuple
    name: str
    causality: str
    variability: str
    description: str
    kind: str
    type: str = "Real"
    python: bool = True
    names: tuple = ()
    extra: dict = field(default_factory=dict)

    def count(self, n: int, nx: int = 0) -> int:
        c, a, b, d = self.size
        return c + a * n + b * n * n + d * nx


_PF_ROWS = ("pf0", "pf1", "pf2")
_VAJ = ("v", "a", "j")

#: the soil FMU (soil_fmu/native/soil_model.c, soil_fmu/fmu_resources/soil_slave.py)
SOIL_LAYOUT = (
    Block("Q", (0, 1, 0, 0), "{p}", "input", "continuous",
          "displacement of {p} at the start of the step", "input", extra={"start": 0.0}),
    Block("V", (0, 1, 0, 0), "v_{p}", "input", "continuous",
          "velocity of {p} at the start of the step", "input", extra={"start": 0.0}),
    Block("A", (0, 1, 0, 0), "a_{p}", "input", "continuous",
          "acceleration of {p} at the start of the step", "input", extra={"start": 0.0}),
    Block("J", (0, 1, 0, 0), "j_{p}", "input", "continuous",
          "jerk of {p} at the start of the step", "input", extra={"start": 0.0}),
    Block("F", (0, 1, 0, 0), "f_{p}", "output", "continuous",
          "soil force (the platform applies it; it feels -f), {p}", "output"),
    Block("M", (0, 1, 0, 0), "m_{p}", "output", "continuous", "memory force C x, {p}",
          "output"),
    Block("DM", (0, 1, 0, 0), "dm_{p}", "output", "continuous",
          "rate of the memory force, {p}", "output"),
    Block("PF0", (0, 1, 0, 0), "pf0_{p}", "output", "continuous",
          "projected force over the next interface_step (motion held), value, {p}", "output"),
    Block("PF1", (0, 1, 0, 0), "pf1_{p}", "output", "continuous",
          "projected force over the next interface_step (motion held), rate, {p}", "output"),
    Block("PF2", (0, 1, 0, 0), "pf2_{p}", "output", "continuous",
          "projected force over the next interface_step (motion held), 2nd rate, {p}",
          "output"),
    Block("WORK", (1, 0, 0, 0), "work", "output", "continuous",
          "work done on the soil since the start, int f . dq (exact in co-simulation; a "
          "state in model exchange)", "state_output",
          extra={"initial": "exact", "start": 0.0}),
    Block("WORK_MEMORY", (1, 0, 0, 0), "work_memory", "output", "continuous",
          "part of the work done by the memory force C x", "state_output",
          extra={"initial": "exact", "start": 0.0}),
    Block("INTERFACE_STEP", (1, 0, 0, 0), "interface_step", "parameter", "tunable",
          "communication step of the projected-force outputs and SJ", "parameter",
          extra={"start": "parameter"}),
    Block("D0", (0, 0, 1, 0), "D0[{i},{j}]", "calculatedParameter", "fixed",
          "D0 entry (f_{pi}, {pj})", "calculated", extra={"initial": "calculated"}),
    Block("D1", (0, 0, 1, 0), "D1[{i},{j}]", "calculatedParameter", "fixed",
          "D1 entry (f_{pi}, {pj})", "calculated", extra={"initial": "calculated"}),
    Block("SJ", (0, 0, 9, 0), "SJ[{r},{c}]", "calculatedParameter", "tunable",
          "d {row} / d {col} (follows interface_step)", "calculated",
          extra={"initial": "calculated"}),
    Block("X", (0, 0, 0, 1), "x[{k}]", "local", "continuous", "internal soil state {k}",
          "state", python=False, extra={"initial": "exact", "start": 0.0}),
    Block("DER_X", (0, 0, 0, 1), "der(x[{k}])", "local", "continuous",
          "rate of internal soil state {k}", "derivative", python=False,
          extra={"derivative": "x[{k}]"}),
    Block("DER_WORK", (1, 0, 0, 0), "der(work)", "local", "continuous",
          "power into the soil, f . v", "derivative", python=False,
          extra={"derivative": "work"}),
    Block("DER_WORK_MEMORY", (1, 0, 0, 0), "der(work_memory)", "local", "continuous",
          "power of the memory force, (C x) . v", "derivative", python=False,
          extra={"derivative": "work_memory"}),
)

#: the platform's fixed Real parameters, in their value-reference order (platform_model.c)
PLATFORM_PARAMETER_NAMES = ("m_r", "J_r", "e_r", "h_r", "m_f", "J_f", "h_f", "beta0", "t_E",
                            "omega0", "t_hold", "max_substep")

#: the rotor-platform FMU (rotor_fmu/native/platform_model.c, .../rotor_slave.py)
PLATFORM_LAYOUT = (
    Block("PAR", (len(PLATFORM_PARAMETER_NAMES), 0, 0, 0), "{name}", "parameter", "fixed",
          "{doc}", "parameter", names=PLATFORM_PARAMETER_NAMES,
          extra={"start": "parameter"}),
    Block("K_IF", (0, 0, 1, 0), "K_if[{i},{j}]", "parameter", "fixed",
          "interface stiffness carried by the platform (f_{pi}, {pj})", "parameter",
          extra={"start": 0.0}),
    Block("C_IF", (0, 0, 1, 0), "C_if[{i},{j}]", "parameter", "fixed",
          "interface damping carried by the platform (f_{pi}, {pj})", "parameter",
          extra={"start": 0.0}),
    Block("SJ", (0, 0, 9, 0), "SJ[{r},{c}]", "parameter", "fixed",
          "interface matrix of the soil (coupling = 1)", "parameter", extra={"start": 0.0}),
    Block("F", (0, 1, 0, 0), "f_{p}", "input", "continuous",
          "force the platform applies to the soil, {p}", "input", extra={"start": 0.0}),
    Block("DF", (0, 1, 0, 0), "df_{p}", "input", "continuous", "rate of that force, {p}",
          "input", extra={"start": 0.0}),
    Block("PF0", (0, 1, 0, 0), "pf0_{p}", "input", "continuous",
          "projected soil force, value, {p}", "input", extra={"start": 0.0}),
    Block("PF1", (0, 1, 0, 0), "pf1_{p}", "input", "continuous",
          "projected soil force, rate, {p}", "input", extra={"start": 0.0}),
    Block("PF2", (0, 1, 0, 0), "pf2_{p}", "input", "continuous",
          "projected soil force, second rate, {p}", "input", extra={"start": 0.0}),
    Block("Q", (0, 1, 0, 0), "{p}", "output", "continuous", "displacement {p}",
          "state_output", extra={"initial": "exact", "start": 0.0}),
    Block("V", (0, 1, 0, 0), "v_{p}", "output", "continuous", "velocity {p}",
          "state_output", extra={"initial": "exact", "start": 0.0}),
    Block("FR", (0, 1, 0, 0), "fr_{p}", "output", "continuous", "unbalance force {p}",
          "output"),
    Block("PV0", (0, 1, 0, 0), "pv0_{p}", "output", "continuous",
          "projected velocity of the last step, value {p}", "output"),
    Block("PV1", (0, 1, 0, 0), "pv1_{p}", "output", "continuous",
          "projected velocity of the last step, rate {p}", "output"),
    Block("PV2", (0, 1, 0, 0), "pv2_{p}", "output", "continuous",
          "projected velocity of the last step, second rate {p}", "output"),
    Block("OMEGA_R", (1, 0, 0, 0), "omega_r", "output", "continuous", "rotor speed",
          "output"),
    Block("PSI", (1, 0, 0, 0), "psi", "output", "continuous", "rotor angle", "output"),
    Block("DER_Q", (0, 1, 0, 0), "der({p})", "local", "continuous", "rate of {p}",
          "derivative", python=False, extra={"derivative": "{p}"}),
    Block("DER_V", (0, 1, 0, 0), "der(v_{p})", "local", "continuous", "acceleration of {p}",
          "derivative", python=False, extra={"derivative": "v_{p}"}),
    Block("PROFILE", (1, 0, 0, 0), "profile", "parameter", "fixed",
          "speed profile: 0 run-up, 1 coast-down, 2 constant", "parameter", type="Integer",
          extra={"start": "parameter"}),
    Block("COUPLING", (1, 0, 0, 0), "coupling", "parameter", "fixed",
          "soil-force representation: 0 f + df tau, 1 the energy-conserving projection "
          "with the soil's SJ", "parameter", type="Integer", extra={"start": "parameter"}),
)


#: the six-DOF platform's fixed Real parameters (the platform file's numbers, then the
#: profile's and the stepper's), in their value-reference order
PLATFORM6_PARAMETER_NAMES = tuple(p[0] for p in PLATFORM6_PARAMETERS) + PLATFORM_PARAMETER_NAMES[7:]


def fmu_parameters(six: bool) -> tuple:
    """``(name, default, unit, description)`` of the platform FMU's fixed Real parameters
    in their value-reference order: planar m_r .. h_f (the paper's numbers; no scaling
    length, the ports are physical) or six DOFs the platform file's numbers
    (:data:`PLATFORM6_PARAMETERS`), then the profile's and the stepper's."""
    from .platform import PLATFORM_PARAMETERS

    own = tuple(p for p in PLATFORM_PARAMETERS if p[0] != "L")
    out = (PLATFORM6_PARAMETERS + own[7:]) if six else own
    names = PLATFORM6_PARAMETER_NAMES if six else PLATFORM_PARAMETER_NAMES
    assert tuple(p[0] for p in out) == names
    return out

#: the six-DOF rotor-platform FMU (rotor_fmu/native/platform_model.c, rotor_slave.py): the
#: planar one's blocks with the six-DOF platform's parameters
PLATFORM6_LAYOUT = (
    Block("PAR", (len(PLATFORM6_PARAMETER_NAMES), 0, 0, 0), "{name}", "parameter", "fixed",
          "{doc}", "parameter", names=PLATFORM6_PARAMETER_NAMES,
          extra={"start": "parameter"}),
) + PLATFORM_LAYOUT[1:]


def variables(layout, ports, nx: int = 0, docs: dict | None = None,
              python: bool = False) -> list[dict]:
    """The FMU's variables in value-reference order.

    Parameters
    ----------
    layout : tuple of Block
        :data:`SOIL_LAYOUT` or :data:`PLATFORM_LAYOUT`.
    ports : list of str
        The FMU's ports (n of them).
    nx : int
        The soil model's number of states.
    docs : dict, optional
        ``{name: description}`` of a block of named scalars (``{doc}``).
    python : bool
        Only the blocks of the Python FMU.

    Returns
    -------
    list of dict
        ``name, causality, variability, description, kind, type, block, index`` and the
        block's ``initial``, ``start``, ``derivative`` where it has them; ``index`` counts
        within the block (0-based).
    """
    ports = list(ports)
    n = len(ports)
    rows = [f"{k}_{p}" for k in _PF_ROWS for p in ports]
    cols = [f"{k}_{p}" for k in _VAJ for p in ports]
    out = []
    for b in layout:
        if python and not b.python:
            continue
        for idx in range(b.count(n, nx)):
            fields = {}
            if b.size == (0, 1, 0, 0):
                fields = {"p": ports[idx]}
            elif b.size == (0, 0, 1, 0):
                i, j = divmod(idx, n)
                fields = {"i": i + 1, "j": j + 1, "pi": ports[i], "pj": ports[j]}
            elif b.size == (0, 0, 9, 0):
                r, c = divmod(idx, 3 * n)
                fields = {"r": r + 1, "c": c + 1, "row": rows[r], "col": cols[c]}
            elif b.size == (0, 0, 0, 1):
                fields = {"k": idx + 1}
            elif b.names:
                fields = {"name": b.names[idx], "doc": (docs or {}).get(b.names[idx], "")}
            v = {"name": b.name.format(**fields), "causality": b.causality,
                 "variability": b.variability, "description": b.description.format(**fields),
                 "kind": b.kind, "type": b.type, "block": b.key, "index": idx}
            for key, val in b.extra.items():
                v[key] = val.format(**fields) if key == "derivative" else val
            out.append(v)
    return out


def c_header(layout, prefix: str, source: str) -> str:
    """The C header of a layout: an enum of its blocks and their sizes ``(c, a, b, d)``,
    and ``<prefix>_offsets`` giving each block's first value reference for n ports and
    nx states (plus the total in the last entry)."""
    P = prefix.upper()
    guard = f"{P}_CONFIG_H"
    lines = [f"/* The {prefix} FMU's variables in value-reference order, block by block.",
             " *",
             f" * Generated by ssi_kernel/fmu_layout.py from {source}, which also writes",
             " * the modelDescription: do not edit, regenerate with",
             " *     python -m ssi_kernel.fmu_layout --write",
             " * A block has c + a n + b n^2 + d nx variables (n ports, nx soil states). */",
             f"#ifndef {guard}", f"#define {guard}", "", "#include <stddef.h>", "",
             "enum {"]
    lines += [f"    {P}_{b.key}," for b in layout]
    lines += [f"    {P}_NBLOCKS", "};", "",
              f"static const unsigned {P}_BLOCK_SIZE[{P}_NBLOCKS][4] = {{"]
    lines += [f"    {{{', '.join(str(x) for x in b.size)}}}, /* {b.name} */" for b in layout]
    lines += ["};", ""]
    for b in layout:  # a block of named scalars: their count, indices and names
        if b.names:
            K = f"{P}_{b.key}"
            lines += [f"#define {K}_COUNT {len(b.names)}", "enum {"]
            lines += [f"    {K}_{nm.upper()}," for nm in b.names]
            lines += ["};", f"static const char *const {K}_NAMES[{K}_COUNT] = {{"]
            lines += [f'    "{nm}",' for nm in b.names]
            lines += ["};", ""]
    lines += [f"/* off[k]: first value reference of block k; off[{P}_NBLOCKS]: the count */",
              f"static void {prefix}_offsets(size_t n, size_t nx, unsigned *off)",
              "{", "    unsigned k, total = 0;",
              f"    for (k = 0; k < {P}_NBLOCKS; k++) {{",
              "        const unsigned *s = " + f"{P}_BLOCK_SIZE[k];",
              "        off[k] = total;",
              "        total += s[0] + s[1] * (unsigned)n + s[2] * (unsigned)(n * n) + "
              "s[3] * (unsigned)nx;",
              "    }",
              f"    off[{P}_NBLOCKS] = total;", "}", "", f"#endif /* {guard} */", ""]
    return "\n".join(lines)


#: the generated headers: (layout, prefix, table name, path relative to the project)
HEADERS = ((SOIL_LAYOUT, "soil", "SOIL_LAYOUT", "soil_fmu/native/soil_config.h"),
           (PLATFORM_LAYOUT, "platform", "PLATFORM_LAYOUT",
            "rotor_fmu/native/platform_config.h"),
           (PLATFORM6_LAYOUT, "platform6", "PLATFORM6_LAYOUT",
            "rotor_fmu/native/platform6_config.h"))


def _main(argv=None) -> int:
    import argparse
    from pathlib import Path

    ap = argparse.ArgumentParser(description="Write (or check) the C headers of the FMUs' "
                                 "variable layouts from ssi_kernel/fmu_layout.py.")
    ap.add_argument("--write", action="store_true", help="write them (default: check)")
    args = ap.parse_args(argv)
    root = Path(__file__).resolve().parent.parent
    stale = []
    for layout, prefix, table, rel in HEADERS:
        text = c_header(layout, prefix, table)
        path = root / rel
        if args.write:
            path.write_text(text)
            print(f"wrote {rel}")
        elif not path.exists() or path.read_text() != text:
            stale.append(rel)
    for rel in stale:
        print(f"{rel} is not what ssi_kernel/fmu_layout.py gives; run python -m "
              "ssi_kernel.fmu_layout --write")
    return 1 if stale else 0


if __name__ == "__main__":
    raise SystemExit(_main())
