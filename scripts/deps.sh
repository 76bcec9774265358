#!/bin/sh
# Installs the Debian packages that building and testing ulpray needs, and only
# those that are missing. Runs apt-get as root, or through sudo otherwise.
#   m4, make                     GMP and MPFR are built from rug's bundled sources (gmp-mpfr-sys)
#   libembree-dev, libclang-dev  Embree 3, and the libclang that bindgen reads its header with
set -eu
PACKAGES="m4 make libembree-dev libclang-dev"
missing=""
for p in $PACKAGES; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" -eq 0 ]; then
    SUDO=""
elif command -v sudo >/dev/null 2>&1; then
    SUDO="sudo"
else
    echo "ulpray needs these Debian packages; as root, run:" >&2
    echo "    apt-get update && apt-get install -y$missing" >&2
    exit 1
fi
echo "installing Debian packages:$missing" >&2
$SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q >&2
$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $missing >&2
