#!/usr/bin/env bash
# What a newcomer does with a fresh clone, taken from README.md itself (issue 19): the install
# command of "## Install", then the two commands of "## Two commands" (the main job, the tests),
# in that order, each timed. The commands are read out of the README, not copied here, so a
# README edit is what gets run; the script fails if the README no longer has them.
#
# Usage:
#   tools/fresh-clone.sh [SOURCE]    clone SOURCE (default: this repository, its HEAD) into a
#                                    new temporary folder and run there: a first build from
#                                    nothing, as on a new machine (about 10 min on two cores)
#   tools/fresh-clone.sh --here      run in the current checkout (CI's checkout is already a
#                                    fresh clone: nothing is cloned or built twice)
#
# Environment:
#   FRESH_CLONE_MAIN_ARGS  extra arguments appended to the main job (CI shortens it, e.g.
#                          "--duration 0.5 -o out/ci.mcap --counts-json out/ci.counts.json")
#   FRESH_CLONE_DRY_RUN=1  print the commands read from the README instead of running them
#   CARGO_INSTALL_ROOT     where `cargo install` puts the binary (default here: target/fresh-
#                          install inside the clone, so nothing outside it is touched); its bin/
#                          is put first on PATH, and `dthsim` must then be found there
#
# `cargo install --path .` builds into the clone's target/ with the release profile, the same
# artifacts `cargo run --release` and `cargo test --release` use, so the install costs the one
# build the README describes and the later steps only build the tests.
set -euo pipefail

here=0
source_repo=""
case "${1:-}" in
  --here) here=1 ;;
  -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
  "") source_repo="$(cd "$(dirname "$0")/.." && pwd)" ;;
  *) source_repo="$1" ;;
esac

if [ "$here" = 1 ]; then
  cd "$(dirname "$0")/.."
else
  work="$(mktemp -d "${TMPDIR:-/tmp}/dthsim-fresh-clone.XXXXXX")"
  echo "== fresh clone of $source_repo into $work/dthsim"
  git clone --quiet "$source_repo" "$work/dthsim"
  cd "$work/dthsim"
fi

readme=README.md
[ -f "$readme" ] || { echo "fresh-clone: no $readme in $(pwd)" >&2; exit 1; }

# The first ```sh block after a heading, without comments and blank lines.
block_after() {
  awk -v h="$1" '
    $0 == h { inside = 1; next }
    inside && /^## / { exit }
    inside && /^```sh/ { code = 1; next }
    inside && code && /^```/ { exit }
    inside && code && !/^[[:space:]]*#/ && NF { print }
  ' "$readme"
}

install_cmd="$(grep -oE '`cargo install (--locked )?--path \.`' "$readme" | head -n 1 | tr -d '`')"
[ -n "$install_cmd" ] || { echo "fresh-clone: README.md names no \`cargo install [--locked] --path .\`" >&2; exit 1; }
case "$install_cmd" in *--locked*) ;; *)
  # without --locked, cargo install ignores Cargo.lock: it resolves the newest versions and
  # builds them a second time (measured: 339 packages re-locked, faer/nalgebra/toml newer)
  echo "fresh-clone: warning: the README's \`$install_cmd\` ignores Cargo.lock (add --locked)" >&2 ;;
esac
mapfile -t two < <(block_after "## Two commands")
if [ "${#two[@]}" -ne 2 ]; then
  echo "fresh-clone: expected the 2 commands of \"## Two commands\" in README.md, found ${#two[@]}:" >&2
  printf '  %s\n' "${two[@]}" >&2
  exit 1
fi
main_cmd="${two[0]}"
test_cmd="${two[1]}"
case "$main_cmd" in "cargo run --release -- run "*) ;; *)
  echo "fresh-clone: the first README command is not the main job (cargo run --release -- run ...): $main_cmd" >&2; exit 1 ;;
esac
case "$test_cmd" in "cargo test"*) ;; *)
  echo "fresh-clone: the second README command is not the test command: $test_cmd" >&2; exit 1 ;;
esac

export CARGO_INSTALL_ROOT="${CARGO_INSTALL_ROOT:-$PWD/target/fresh-install}"
export PATH="$CARGO_INSTALL_ROOT/bin:$PATH"

step() {
  local name="$1"; shift
  echo "== $name: $*"
  if [ "${FRESH_CLONE_DRY_RUN:-0}" = 1 ]; then return 0; fi
  local t0=$SECONDS
  eval "$@"
  echo "== $name: done in $((SECONDS - t0)) s"
}

step "install (README, Install)" "$install_cmd"
found="$(command -v dthsim || true)"
if [ "${FRESH_CLONE_DRY_RUN:-0}" != 1 ] && [ "$found" != "$CARGO_INSTALL_ROOT/bin/dthsim" ]; then
  echo "fresh-clone: after the install, dthsim on PATH is '$found', not $CARGO_INSTALL_ROOT/bin/dthsim" >&2
  exit 1
fi
step "the installed binary runs an example as written" "dthsim check scenarios/paper-l1-128m.toml > /dev/null"
step "main job (README, Two commands)" "$main_cmd ${FRESH_CLONE_MAIN_ARGS:-}"
step "tests (README, Two commands)" "$test_cmd"
if [ "${FRESH_CLONE_DRY_RUN:-0}" = 1 ]; then echo "== fresh clone: dry run, nothing was run"; exit 0; fi
echo "== fresh clone: the README's install, main job and tests passed in $(pwd)"
