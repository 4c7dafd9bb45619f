#!/usr/bin/env bash
# Regenerate the LCM message bindings from lcm_types/*.lcm with the official lcm-gen of the lcm wheel.
#
#   bash scripts/gen-lcm.sh                 Python bindings into bt_nao/msgs/ (committed)
#   bash scripts/gen-lcm.sh --ppath DIR     the same tree into DIR instead (the staleness test uses it)
#   bash scripts/gen-lcm.sh --java [--jar F] also build build/java/bt_nao_msgs.jar, or F (lcm-gen -j + javac
#                                           against the lcm.jar the wheel ships), for lcm-spy:
#                                           CLASSPATH=build/java/bt_nao_msgs.jar .venv/bin/lcm-spy
#
# The types live in LCM package bt_nao_msgs; Python gets it under bt_nao.msgs via --package-prefix
# (the prefix does not change fingerprints), so: from bt_nao.msgs.bt_nao_msgs import map_update_t.
set -euo pipefail
cd "$(dirname "$0")/.."

python=${PYTHON:-.venv/bin/python}
# the lcm-gen next to that interpreter (the one the lcm wheel installed)
lcm_gen=${LCM_GEN:-$(dirname "$python")/lcm-gen}
out=bt_nao/msgs
java=0
jar_out=build/java/bt_nao_msgs.jar
while [ $# -gt 0 ]; do
    case "$1" in
        --ppath) out=$2; shift 2 ;;
        --java) java=1; shift ;;
        --jar) jar_out=$2; shift 2 ;;
        *) echo "usage: bash scripts/gen-lcm.sh [--ppath DIR] [--java [--jar FILE]]" >&2; exit 2 ;;
    esac
done

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# lcm-gen writes the whole prefix tree (bt_nao/__init__.py too): keep only bt_nao/msgs.
"$lcm_gen" -p --package-prefix bt_nao.msgs --ppath "$tmp/py" lcm_types/*.lcm
rm -rf "$out"
mkdir -p "$(dirname "$out")"
cp -r "$tmp/py/bt_nao/msgs" "$out"

if [ "$java" -eq 1 ]; then
    lcm_jar=$("$python" -c 'import os, lcm; print(os.path.normpath(os.path.join(os.path.dirname(lcm.__file__), "..", "share", "java", "lcm.jar")))')
    [ -f "$lcm_jar" ] || { echo "gen-lcm.sh: no lcm.jar at $lcm_jar" >&2; exit 1; }
    command -v javac >/dev/null || { echo "gen-lcm.sh: javac missing: run bash scripts/system-packages.sh" >&2; exit 1; }
    "$lcm_gen" -j --jpath "$tmp/java" lcm_types/*.lcm
    mkdir -p "$tmp/classes" "$(dirname "$jar_out")"
    javac -nowarn -cp "$lcm_jar" -d "$tmp/classes" $(find "$tmp/java" -name '*.java')
    jar cf "$jar_out" -C "$tmp/classes" .
    echo "wrote $jar_out"
fi
