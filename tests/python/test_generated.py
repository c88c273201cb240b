"""generated/ must be what derive produces from machines/ (fails with a diff when stale)."""
import subprocess
import sys


def test_generated_code_is_up_to_date(root):
    proc = subprocess.run([sys.executable, "-m", "derive", "--check"], cwd=root,
                          capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, (
        "generated/ is stale; run `python -m derive` and commit. Diff:\n" + proc.stdout[-20000:] + proc.stderr)


def test_generated_banner_has_no_timestamp(root):
    for path in (root / "generated" / "pkmsens" / "gen").glob("*.hpp"):
        head = path.read_text().splitlines()[:6]
        assert any("DO NOT EDIT" in line for line in head), path
        assert any("python -m derive" in line for line in head), path
        assert not any(any(w in line.lower() for w in ("date", "time:", "20", "utc")) for line in head[1:2]), path
