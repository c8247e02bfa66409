"""``python tools/timedomain_figures.py [DIR]``: the time-domain figures of ``docs/timedomain/``, made by running
``lineanalog step`` and ``lineanalog pulse`` on bundled netlists (see that folder's README)."""

from __future__ import annotations

__all__ = ["main"]


def main(argv=None) -> int:
    """Regenerate docs/timedomain/*.png by running ``lineanalog step`` and ``lineanalog pulse`` on bundled
    netlists into a scratch folder and keeping their figures under descriptive names."""
    import argparse
    import tempfile
    from pathlib import Path

    from lineanalog.cli import main as cli
    from lineanalog.io.files import atomic_write_bytes

    parser = argparse.ArgumentParser(prog="python tools/timedomain_figures.py",
                                     description="Regenerate the time-domain figures of the documentation.")
    parser.add_argument("directory", nargs="?", default="docs/timedomain", help="where the PNGs go")
    args = parser.parse_args(argv)
    target = Path(args.directory)
    target.mkdir(parents=True, exist_ok=True)
    runs = [
        (["step", "trifurcation", "--matched-source", "--cells", "80"],
         {"wave_diagram.png": "step-junction-wave-diagram.png", "step_pressure.png": "step-junction-pressure.png"}),
        (["step", "dog-aorta-fig6", "--matched-source", "--cells", "200", "--sites-per-vessel", "5"],
         {"wave_diagram.png": "step-taper-wave-diagram.png", "step_pressure.png": "step-taper-pressure.png"}),
        (["pulse", "dog-aorta-fig6"],
         {"pulse_along_path.png": "pulse-dog-aorta-along-path.png", "terminal_waveforms.png":
          "pulse-dog-aorta-terminals.png", "wave_diagram.png": "pulse-dog-aorta-wave-diagram.png"}),
    ]
    with tempfile.TemporaryDirectory() as scratch:
        for k, (command, keep) in enumerate(runs):
            out = Path(scratch) / str(k)
            print("lineanalog " + " ".join(command))
            status = cli(command + ["-o", str(out)])
            if status:
                return status
            for name, new in keep.items():
                atomic_write_bytes(target / new, (out / name).read_bytes())
                print(f"wrote {target / new}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
