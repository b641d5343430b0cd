#!/usr/bin/env bash
# Freezes a `tptf` binary together with the simulator source it was built from, so that a long
# grid can run from the copy while the work tree moves on: a binary refuses workers that run
# other `ravens_sim` source than its own (docs/faults.md), so without a copy an edit of the
# Python stops every later run of the grid.
#
#   scripts/snapshot.sh DIR [BINARY]          (`make snapshot SNAPSHOT=DIR` builds, then runs this)
#   scripts/snapshot.sh --commit REV DIR      (`make snapshot SNAPSHOT=DIR COMMIT=REV`)
#
# writes DIR/<commit>/ holding the binary (`tptf-bin`), the commit's `ravens_bridge/python`
# and `tptf`, a wrapper that puts that source first on PYTHONPATH, sets TPTF_PYTHON to this
# checkout's .venv (unless already set) and runs the binary; the last
# line of output is the wrapper's path, for `make grid-reproduce TPTF=<it> ...`. BINARY
# (default target/release/tptf) must have been built from HEAD with every tracked file
# committed, which the script checks (`tptf machine --json`'s build_commit), so the snapshot is
# one commit. An existing snapshot of the commit is kept; a partial one is never left behind.
#
# --commit freezes an earlier commit instead: what a grid started at that commit needs to go on
# with the same binary on a new machine, or after the tree moved on. It checks the commit out
# into a temporary git worktree (removed afterwards), builds it there with `$CARGO` (default
# cargo) against this checkout's .venv and into this checkout's target/ (the dependencies are
# shared, so only the workspace's own crates compile), and snapshots that build. LIBTORCH is
# set to the torch of this checkout's .venv, not left to the commit's relative
# .cargo/config.toml: that would resolve inside the worktree, and the binary's library path
# (RUNPATH) would name a directory that is gone once the worktree is. The snapshot is run once
# after the worktree is removed and must report the commit, or it is deleted. The .venv must
# hold the commit's pinned packages: the script refuses when requirements.lock or the
# simulator's pyproject.toml differ from the commit's. The release binary it leaves in target/
# is the commit's, so it removes it: `make build` builds HEAD's again.
set -euo pipefail

die() {
  echo "snapshot: $*" >&2
  exit 1
}

usage="usage: scripts/snapshot.sh DIR [BINARY] | scripts/snapshot.sh --commit REV DIR"
root=$(git rev-parse --show-toplevel) || die "not inside a git checkout"
self=$(cd "$(dirname "$0")" && pwd)/$(basename "$0")

if [ "${1:-}" = "--commit" ]; then
  [ $# -eq 3 ] || die "$usage"
  commit=$(git -C "$root" rev-parse --verify --quiet "$2^{commit}") || die "$2: no such commit in $root"
  mkdir -p "$3"
  dir=$(cd "$3" && pwd)
  if [ -e "$dir/$commit/tptf" ]; then
    echo "snapshot: $dir/$commit exists, kept" >&2
    echo "$dir/$commit/tptf"
    exit 0
  fi
  [ -e "$root/.venv" ] || die "$root/.venv does not exist: make setup first"
  for pinned in requirements.lock ravens_bridge/python/pyproject.toml; do
    git -C "$root" diff --quiet "$commit" -- "$pinned" ||
      die "$pinned differs between $commit and $root, so .venv does not hold that commit's packages"
  done
  libtorch=${LIBTORCH:-$("$root/.venv/bin/python" -c \
    'import importlib.util; print(importlib.util.find_spec("torch").submodule_search_locations[0])')} ||
    die "$root/.venv/bin/python does not find torch: make setup first"
  worktree=$(mktemp -d "${TMPDIR:-/tmp}/tptf-snapshot-XXXXXX")
  remove_worktree() {
    git -C "$root" worktree remove --force "$worktree" >/dev/null 2>&1 || true
    rm -rf "$worktree"
    git -C "$root" worktree prune
  }
  trap remove_worktree EXIT
  git -C "$root" worktree add --quiet --detach "$worktree" "$commit"
  ln -s "$root/.venv" "$worktree/.venv"
  echo "snapshot: building $commit in $worktree (target dir $root/target, LIBTORCH $libtorch)" >&2
  (cd "$worktree" && LIBTORCH="$libtorch" CARGO_TARGET_DIR="$root/target" "${CARGO:-cargo}" build --release -p tptf-cli) ||
    die "building $commit failed"
  wrapper=$(cd "$worktree" && "$self" "$dir" "$root/target/release/tptf" | tail -n 1)
  rm -f "$root/target/release/tptf"
  echo "snapshot: removed $root/target/release/tptf, $commit's build; make build builds HEAD's" >&2
  remove_worktree
  trap - EXIT
  built=$("$wrapper" machine --json 2>&1 | sed -n 's/^ *"build_commit": *"\([^"]*\)".*/\1/p') || true
  if [ "$built" != "$commit" ]; then
    rm -rf "${wrapper%/tptf}"
    die "the snapshot of $commit does not run without its build worktree (\`$wrapper machine --json\` reports no build_commit $commit), so it was deleted"
  fi
  echo "$wrapper"
  exit 0
fi

[ $# -ge 1 ] && [ $# -le 2 ] || die "$usage"
binary=${2:-$root/target/release/tptf}
[ -x "$binary" ] || die "$binary: no executable binary (make build)"
[ -z "$(git -C "$root" status --porcelain --untracked-files=no)" ] ||
  die "$root has uncommitted changes to tracked files: commit them first, so that the snapshot is a commit"
commit=$(git -C "$root" rev-parse HEAD)
built=$("$binary" machine --json | sed -n 's/^ *"build_commit": *"\([^"]*\)".*/\1/p')
[ "$built" = "$commit" ] ||
  die "$binary was built from ${built:-an unknown commit}, HEAD is $commit: rebuild it (make build)"

mkdir -p "$1"
dest=$(cd "$1" && pwd)/$commit
if [ -e "$dest/tptf" ]; then
  echo "snapshot: $dest exists, kept" >&2
  echo "$dest/tptf"
  exit 0
fi
tmp=$(mktemp -d "$dest.tmp.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
cp "$binary" "$tmp/tptf-bin"
git -C "$root" archive "$commit" ravens_bridge/python | tar -x -C "$tmp"
# The simulator's interpreter: this checkout's .venv (its real path, so that a snapshot built
# in a temporary worktree names the checkout's, not the worktree's link), unless the caller
# sets TPTF_PYTHON. Without it a snapshot run outside the checkout finds no .venv above its
# directory and falls back to the system python, which lacks the simulator's packages.
python_line=
if [ -x "$root/.venv/bin/python" ]; then
  venv=$(cd "$root/.venv" && pwd -P)
  python_line="TPTF_PYTHON=\"\${TPTF_PYTHON:-$venv/bin/python}\"
export TPTF_PYTHON"
fi
cat >"$tmp/tptf" <<EOF
#!/bin/sh
# tptf at $commit with that commit's simulator source (scripts/snapshot.sh).
PYTHONPATH="$dest/ravens_bridge/python\${PYTHONPATH:+:\$PYTHONPATH}"
export PYTHONPATH
$python_line
exec "$dest/tptf-bin" "\$@"
EOF
chmod +x "$tmp/tptf"
rm -rf "$dest"
mv "$tmp" "$dest"
trap - EXIT
echo "snapshot: $dest (binary and simulator source of $commit)" >&2
echo "$dest/tptf"
