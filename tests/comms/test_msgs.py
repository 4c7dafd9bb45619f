"""The committed bindings match the .lcm files, and every type is distinguishable on the wire."""

from __future__ import annotations

import filecmp
import os
import subprocess
import sys
from pathlib import Path

from bt_nao.comms.types import ALL_TYPES, BY_FINGERPRINT, type_of
from bt_nao.msgs import bt_nao_msgs

REPO = Path(__file__).resolve().parents[2]


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*.py"))}


def test_generated_bindings_are_not_stale(tmp_path):
    out = tmp_path / "msgs"
    env = {**os.environ, "PYTHON": sys.executable}
    subprocess.run(["bash", str(REPO / "scripts/gen-lcm.sh"), "--ppath", str(out)], check=True, cwd=REPO, env=env)
    committed = _tree(REPO / "bt_nao/msgs")
    fresh = _tree(out)
    assert sorted(fresh) == sorted(committed), "run bash scripts/gen-lcm.sh: the set of generated files changed"
    stale = [name for name in fresh if fresh[name] != committed[name]]
    assert not stale, f"run bash scripts/gen-lcm.sh: stale bindings {stale}"
    assert not filecmp.dircmp(out, REPO / "bt_nao/msgs").diff_files


def test_every_lcm_file_has_a_registered_type():
    names = {p.stem for p in (REPO / "lcm_types").glob("*.lcm")}
    assert names == {t.__name__ for t in ALL_TYPES}
    assert all(hasattr(bt_nao_msgs, n) for n in names)


def test_fingerprints_are_distinct():
    prints = [t._get_packed_fingerprint() for t in ALL_TYPES]
    assert len(set(prints)) == len(prints)
    assert len(BY_FINGERPRINT) == len(ALL_TYPES)


def test_type_of_recognises_every_type_and_nothing_else():
    for t in ALL_TYPES:
        assert type_of(t().encode()) is t
    assert type_of(b"\x00" * 8 + b"junk") is None
    assert type_of(b"") is None


JAVA_READER = """
import java.nio.file.*;
import bt_nao_msgs.map_update_t;
public class ReadUpdate {
    public static void main(String[] args) throws Exception {
        map_update_t m = new map_update_t(Files.readAllBytes(Paths.get(args[0])));
        System.out.println(m.sender + " " + m.seq + " " + m.kind + " " + m.pose.x + " " + m.d_right);
    }
}
"""


def test_java_bindings_decode_what_python_encodes(tmp_path):
    """The jar for lcm-spy is built from the same .lcm files: same fingerprints, same layout."""
    import lcm

    from bt_nao.msgs.bt_nao_msgs import map_update_t

    jar = tmp_path / "msgs.jar"
    env = {**os.environ, "PYTHON": sys.executable}
    subprocess.run(["bash", str(REPO / "scripts/gen-lcm.sh"), "--ppath", str(tmp_path / "py"), "--java", "--jar", str(jar)],
                   check=True, cwd=REPO, env=env, capture_output=True)
    lcm_jar = Path(lcm.__file__).parent.parent / "share/java/lcm.jar"
    msg = map_update_t()
    msg.sender, msg.seq, msg.kind, msg.pose.x, msg.d_right = "nao1", 7, 3, 1.25, float("inf")
    (tmp_path / "msg.bin").write_bytes(msg.encode())
    (tmp_path / "ReadUpdate.java").write_text(JAVA_READER)
    classpath = f"{jar}:{lcm_jar}:{tmp_path}"
    subprocess.run(["javac", "-cp", classpath, "-d", str(tmp_path), str(tmp_path / "ReadUpdate.java")], check=True)
    out = subprocess.run(["java", "-cp", classpath, "ReadUpdate", str(tmp_path / "msg.bin")],
                         check=True, capture_output=True, text=True).stdout
    assert out.split() == ["nao1", "7", "3", "1.25", "Infinity"]
