#!/usr/bin/env bash
# Freezes a `tptf` binary together with the simulator source it was built from, so that a long
# grid can run from the copy while the work tree moves on: a binary refuses workers that run
# other `ravens_sim` source than its own (docs/faults.md), so without a copy an edit of the
# Python stops every later run of the grid.
#
#   scripts/snapshot.sh DIR [BINARY]      (`make snapshot SNAPSHOT=DIR` builds, then runs this)
#
# writes DIR/<commit>/ holding the binary (`tptf-bin`), the commit's `ravens_bridge/python`
# and `tptf`, a wrapper that puts that source first on PYTHONPATH and runs the binary; the last
# line of output is the wrapper's path, for `make grid-reproduce TPTF=<it> ...`. BINARY
# (default target/release/tptf) must have been built from HEAD with every tracked file
# committed, which the script checks (`tptf machine --json`'s build_commit), so the snapshot is
# one commit. An existing snapshot of the commit is kept; a partial one is never left behind.
set -euo pipefail

die() {
  echo "snapshot: $*" >&2
  exit 1
}

[ $# -ge 1 ] && [ $# -le 2 ] || die "usage: scripts/snapshot.sh DIR [BINARY]"
root=$(git rev-parse --show-toplevel) || die "not inside a git checkout"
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
cat >"$tmp/tptf" <<EOF
#!/bin/sh
# tptf at $commit with that commit's simulator source (scripts/snapshot.sh).
PYTHONPATH="$dest/ravens_bridge/python\${PYTHONPATH:+:\$PYTHONPATH}"
export PYTHONPATH
exec "$dest/tptf-bin" "\$@"
EOF
chmod +x "$tmp/tptf"
rm -rf "$dest"
mv "$tmp" "$dest"
trap - EXIT
echo "snapshot: $dest (binary and simulator source of $commit)" >&2
echo "$dest/tptf"
