#!/usr/bin/env bash
# Install a one-node Slurm cluster's packages from Debian (slurmctld, slurmd,
# slurm-client, munge), idempotently and quietly.
#
# Exit codes:
#   0  the packages are installed (now or already)
#   3  they cannot be installed (not root, no apt, no registry, apt failure):
#      a caller should SKIP rather than fail
set -euo pipefail

PKGS=(slurmctld slurmd slurm-client munge)

log() { printf 'slurm/install: %s\n' "$*" >&2; }
skip() { log "SKIP: $*"; exit 3; }

missing=()
have_all() {
    missing=()
    local p status
    for p in "${PKGS[@]}"; do
        status=$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null || true)
        [[ "$status" == installed ]] || missing+=("$p")
    done
    [[ ${#missing[@]} -eq 0 ]]
}

command -v dpkg-query >/dev/null 2>&1 || skip "dpkg-query not found: not a Debian-like system"

if have_all; then
    exit 0
fi

command -v apt-get >/dev/null 2>&1 || skip "apt-get not found; missing packages: ${missing[*]}"
[[ $(id -u) -eq 0 ]] || skip "must run as root to install: ${missing[*]}"

export DEBIAN_FRONTEND=noninteractive
aptlog=$(mktemp)
trap 'rm -f "$aptlog"' EXIT

log "installing ${missing[*]}"
if ! apt-get update -qq >"$aptlog" 2>&1; then
    tail -n 20 "$aptlog" >&2
    skip "apt-get update failed (no package registry?)"
fi
if ! apt-get install -y -qq --no-install-recommends "${PKGS[@]}" >"$aptlog" 2>&1; then
    tail -n 20 "$aptlog" >&2
    skip "apt-get install ${PKGS[*]} failed"
fi

have_all || skip "still missing after apt-get install: ${missing[*]}"
log "installed ${PKGS[*]}"
