"""Rebuild benchmarks/README.md from the results_<area>.md files the benchmark scripts write."""

from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = (
    "hook",
    "stokes",
    "swim",
    "rod",
    "helix",
    "flick",
    "flick_floquet",
    "flick_floquet_convergence",
    "flick_floquet_convergence_quick_pieces",
    "flick_floquet_convergence_quick_pieces_kh042",
    "flick_floquet_convergence_quick_pieces_kh035",
    "flick_floquet_onset_small",
    "flick_rigid_kh",
    "flick_onset_trace",
    "flick_onset_direct",
    "flick_onset_direct_helix",
    "flick_floquet_resolution_helix",
    "flick_floquet_onset_default",
    "flick_floquet_onset_fine",
    "flick_floquet_resolution_fine",
    "flick_floquet_geometry",
    "flick_floquet_geometry_default",
    "flick_resolution",
    "flick_steps",
    "sweep",
    "fit_recovery",
    "peers",
    "peers_resolution",
    "compilation",
    "compilation_flick",
    "compilation_stability",
)

HEADER = """# Benchmarks

Each script times a jaxflick computation against a baseline of the same computation run in
the same process (SciPy `solve_ivp`, a NumPy implementation, or the machine's dgemm rate), warms
up first, calls `block_until_ready()`, and reports compile time separately from run time.
Ratios, not absolute times, are the result: the machines are shared 2-core VMs. Timed
assertions are never part of the tests.

Run all: `bash benchmarks/run_all.sh [--quick]` (rewrites this file from the results below).

"""


def main():
    parts = [HEADER]
    for area in ORDER:
        path = HERE / f"results_{area}.md"
        if not path.exists():  # a --quick run only
            path = HERE / f"results_{area}_quick.md"
        if not path.exists() and any(
            (HERE / f"results_{o}.md").exists() for o in ORDER if o.startswith(area + "_")
        ):
            continue  # run by parts (e.g. compilation.py --commands flick): listed below
        if path.exists():
            text = path.read_text().strip()
            # demote the file's own title one level
            text = "\n".join("#" + ln if ln.startswith("#") else ln for ln in text.splitlines())
            parts.append(text + "\n\n")
        else:
            parts.append(f"## {area}\n\nNot run yet (`benchmarks/run_all.sh`).\n\n")
    (HERE / "README.md").write_text("".join(parts).rstrip() + "\n")
    print(f"wrote {HERE / 'README.md'}")


if __name__ == "__main__":
    main()
