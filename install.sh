#!/usr/bin/env bash
# Install whitted and what it needs on a fresh Debian/Ubuntu machine or anywhere with Python 3.11+.
#
#   bash install.sh            # libLLVM for Mitsuba's fast variant (when possible), then the package
#
# The Mitsuba harness runs Mitsuba's llvm_ad_rgb variant when a libLLVM 16 or
# newer is on the machine (Debian's libllvm19); without it, it falls back to
# the slower scalar_rgb variant, so a failed system install is not fatal.
set -euo pipefail
cd "$(dirname "$0")"

have_llvm() {  # a libLLVM 16 or newer in the usual places
    local f
    for f in /usr/lib/*/libLLVM.so.1[6-9]* /usr/lib/*/libLLVM-1[6-9]*.so* /usr/lib/*/libLLVM.so.[2-9][0-9]* \
             /usr/lib/llvm-1[6-9]/lib/libLLVM*.so*; do
        [ -e "$f" ] && return 0
    done
    return 1
}

if ! have_llvm && command -v apt-get >/dev/null 2>&1; then
    SUDO=""
    [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1 && SUDO="sudo -n"
    if [ "$(id -u)" -eq 0 ] || [ -n "$SUDO" ]; then
        echo "install.sh: installing Debian's libllvm19 for Mitsuba's llvm variant"
        { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libllvm19; } \
            || echo "install.sh: could not install libllvm19; the Mitsuba harness will use scalar_rgb"
    else
        echo "install.sh: not root; skipping libllvm19 (the Mitsuba harness will use scalar_rgb)"
    fi
fi

python3 -m pip install --disable-pip-version-check -q -e ".[dev]"
