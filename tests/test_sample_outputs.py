"""Every output the bundled samples make is byte-identical to the recorded one.

Speed work must not change a program or a report (issue "Performance"): the commands of the
README and docs/commands.md run on ``samples/`` in process, and the SHA-256 of each file they
write and of their console output (paths replaced by ``<out>`` and ``<samples>``) is compared
with ``tests/sample_outputs.sha256``. The samples are copied with a fixed modification time
(:data:`SAMPLE_TIME`; a program header's date is its input's) and ``post`` reads stdin with
``SOURCE_DATE_EPOCH`` set to it. A deliberate change of an output regenerates that file::

    python tests/test_sample_outputs.py

and the diff of the digests goes into the commit that changes the output, with the reason.

The digests hold for the numpy and SciPy releases they were recorded with (the file's first
line): other releases round the calibration's and the hemming loop's fits differently in the
last digits (numpy 2.5 with SciPy 1.18 does), so there the test is skipped, naming both.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO / "samples"
DIGESTS = Path(__file__).with_name("sample_outputs.sha256")
SAMPLE_TIME = 1_765_753_200            # 2025-12-14 23:00 UTC [s since the epoch]: the date in the headers

#: (name of the console log, arguments; "{out}" is the output folder, "{samples}" the samples').
COMMANDS = (
    ("convert_mh80", "convert {samples}/part.cls --robot mh80 -o {out}/part.jbi --report {out}/convert_mh80.json"),
    ("convert_lr", "convert {samples}/part.cls --robot lrmate200ic -o {out}/part.ls --report {out}/convert_lr.json"),
    ("convert_kr", "convert {samples}/part.cls --robot kr120r2500pro -o {out}/part.src --report {out}/convert_kr.json"),
    ("convert_cart", "convert {samples}/part.cls --robot mh80 --cartesian -o {out}/cart/part.jbi"),
    ("check_mh80", "check {out}/PART.JBI --against {samples}/part.cls --robot mh80 --report {out}/check_mh80.json"),
    ("check_lr", "check {out}/PART.LS --against {samples}/part.cls --robot lrmate200ic --report {out}/check_lr.json"),
    ("hem", "hem {samples}/door.csv --forces {samples}/f.csv --measured {samples}/trial.csv -o {out}/door.ls "
            "--report {out}/hem.json"),
    ("calibrate", "calibrate {samples}/meas.csv --robot mh80 -o {out}/mh80-identified.toml --report {out}/cal.json"),
)


def _normalised(data: bytes, out: Path, samples: Path) -> bytes:
    """``data`` with the output and samples folders written as ``<out>`` and ``<samples>``."""
    for folder, name in ((out, b"<out>"), (samples, b"<samples>")):
        data = data.replace(str(folder).encode(), name)
    return data


def _samples_copy(folder: Path) -> Path:
    """The samples copied into ``folder``, each changed last at :data:`SAMPLE_TIME`."""
    samples = folder / "samples"
    samples.mkdir()
    for source in sorted(SAMPLES.glob("*.c*")):         # part.cls and the hem/calibrate CSV files
        shutil.copyfile(source, samples / source.name)
        os.utime(samples / source.name, (SAMPLE_TIME, SAMPLE_TIME))
    return samples


def sample_outputs(folder: Path) -> dict[str, str]:
    """Run :data:`COMMANDS` and ``post`` in ``folder``; SHA-256 of every file and console log by name."""
    from robopp.cli import main

    samples, out = _samples_copy(folder), folder / "out"
    (out / "cart").mkdir(parents=True)
    logs = {}
    runner = CliRunner()
    with warnings.catch_warnings():
        warnings.simplefilter("default")       # the commands print their warnings; none is a test failure here
        for name, command in COMMANDS:
            result = runner.invoke(main, command.format(out=out, samples=samples).split(), catch_exceptions=False)
            logs[f"{name}.log"] = f"exit {result.exit_code}\n{result.output}".encode()
        post = runner.invoke(main, ["post", "--robot", "mh80"], input=(samples / "part.cls").read_bytes(),
                             env={"SOURCE_DATE_EPOCH": str(SAMPLE_TIME)}, catch_exceptions=False)
        logs["post.jbi"] = post.stdout_bytes
    files = {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
    return {name: hashlib.sha256(_normalised(data, out, samples)).hexdigest()
            for name, data in sorted({**files, **logs}.items())}


def numerics() -> str:
    """The numpy and SciPy releases (major.minor) outputs are recorded with: ``numpy 2.4, scipy 1.17``."""
    import numpy
    import scipy

    return ", ".join(f"{m.__name__} {'.'.join(m.__version__.split('.')[:2])}" for m in (numpy, scipy))


def _recorded() -> tuple[str, dict[str, str]]:
    """(the :func:`numerics` the digests were recorded with, the digests by name)."""
    first, *lines = DIGESTS.read_text(encoding="ascii").splitlines()
    return first.removeprefix("# recorded with "), dict(reversed(line.split("  ", 1)) for line in lines if line)


def _recorded_here() -> dict[str, str]:
    """The recorded digests; the test is skipped where the numerics are not those they were recorded with."""
    numbers, recorded = _recorded()
    if numbers != numerics():
        pytest.skip(f"the digests were recorded with {numbers}, this is {numerics()}: regenerate them here "
                    f"(python tests/test_sample_outputs.py) to compare outputs before and after a change")
    return recorded


@pytest.mark.filterwarnings("default")
def test_every_sample_output_is_byte_identical_to_the_recorded_one(tmp_path):
    recorded = _recorded_here()
    now = sample_outputs(tmp_path)
    changed = sorted(name for name in set(now) | set(recorded) if now.get(name) != recorded.get(name))
    assert not changed, (f"sample outputs differ from {DIGESTS.name}: {', '.join(changed)} "
                         f"(a deliberate change: python tests/test_sample_outputs.py, and say why in the commit)")


@pytest.mark.filterwarnings("default")
def test_the_outputs_are_the_same_when_the_gamma_search_runs_on_two_cores(tmp_path, monkeypatch):
    """The samples' γ searches in chunks of 12 samples, the second half of each grid pass in a forked
    child (:mod:`robopp.forking`, on for the command line): every output as on one core (compared
    in the run, so on any numpy and SciPy)."""
    from robopp import forking
    from robopp.redundancy import dp

    if not sys.platform.startswith("linux"):
        pytest.skip("robopp forks on Linux only")
    forks = []
    fork = os.fork

    def counted_fork():
        forks.append(1)
        return fork()

    monkeypatch.setattr(os, "fork", counted_fork)
    monkeypatch.setattr(forking, "_allowed", False)        # restored after the test: the command line turns it on
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    one_core = sample_outputs(tmp_path / "one")            # the samples' searches are too short to fork
    assert not forks
    monkeypatch.setattr(dp, "_CHUNK", 256)                 # 4 * (256 // 72) = 12 samples a chunk
    monkeypatch.setattr(dp, "_FORK_CHUNKS", 2)
    two_cores = sample_outputs(tmp_path / "two")
    changed = sorted(name for name in set(one_core) | set(two_cores) if one_core.get(name) != two_cores.get(name))
    assert not changed, f"outputs differ when the γ search forks: {', '.join(changed)}"
    assert len(forks) >= 4, len(forks)                     # the three conversions and post forked


if __name__ == "__main__":
    with tempfile.TemporaryDirectory(prefix="robopp-samples-") as folder:
        digests = sample_outputs(Path(folder))
    lines = [f"# recorded with {numerics()}\n", *(f"{digest}  {name}\n" for name, digest in digests.items())]
    DIGESTS.write_text("".join(lines), encoding="ascii")
    print(f"{DIGESTS}: {len(digests)} outputs")
    sys.exit(0)
