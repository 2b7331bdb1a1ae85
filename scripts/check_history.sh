#!/usr/bin/env bash
# Fails when the sources or the user documentation narrate their own development history: commit
# hashes and session/issue references belong in commit messages, not in comments or docs.
#   bash scripts/check_history.sh [ROOT]      (default: the repository this script is in)
# Searched: ROOT/src, ROOT/solvers, ROOT/README.md, ROOT/docs (text files only). Reported, one a
# line as FILE:LINE: MATCH, and exit status 1 when any is found (0 when none, 2 on bad usage):
#   - a hex word of 7 to 40 characters with both a letter and a digit (a commit hash such as
#     b28c19b); hex literals such as 0x9e3779b9 are one word with their 0x, and numbers such as
#     1.397959e-04 or 12345e6 are left out, so neither matches;
#   - "session N", "issue N" (N a digit) and "before commit", in any case.
set -u
root=${1:-"$(cd "$(dirname "$0")/.." && pwd)"}
if [ $# -gt 1 ] || [ ! -d "$root" ]; then
  echo "usage: $0 [ROOT]   (ROOT: a source tree with src/, solvers/, README.md, docs/)" >&2
  exit 2
fi
cd "$root" || exit 2
targets=()
for t in src solvers README.md docs; do
  [ -e "$t" ] && targets+=("$t")
done
if [ ${#targets[@]} -eq 0 ]; then
  echo "$0: nothing to search in $root (no src/, solvers/, README.md or docs/)" >&2
  exit 2
fi

# (?![0-9]+e[0-9]*\b): not a number in scientific notation such as the 397959e of 1.397959e-04
hex='\b(?![0-9]+e[0-9]*\b)(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b'
narration='\b(session [0-9]+|issue [0-9]+|before commit)'

found=$( { grep -rInoP "$hex" "${targets[@]}"; grep -rInoiP "$narration" "${targets[@]}"; } | sort -t: -k1,1 -k2,2n -s | uniq)
if [ -n "$found" ]; then
  echo "$found"
  n=$(printf '%s\n' "$found" | wc -l)
  files=$(printf '%s\n' "$found" | cut -d: -f1 | sort -u | wc -l)
  echo "check_history: $n commit hash(es) or history reference(s) in $files file(s); history belongs in commit messages" >&2
  exit 1
fi
echo "check_history: no commit hashes or history references in ${targets[*]}"
exit 0
