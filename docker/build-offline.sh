#!/usr/bin/env bash
# The tankguard image without a container registry: a Debian minbase root made by debootstrap
# (the Debian archive is enough) imported as the base, and a wheelhouse of the project made on
# this host by pip, installed in the image with --no-index. The base is made once.
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-.venv/bin/python}
base=tankguard-base:bookworm
work=build/docker

if ! docker image inspect "$base" >/dev/null 2>&1; then
    rm -rf "$work/rootfs"
    mkdir -p "$work"
    debootstrap --variant=minbase \
        --include=python3,python3-venv,libgomp1,libegl1,libgl1,ca-certificates \
        bookworm "$work/rootfs" http://deb.debian.org/debian
    tar -C "$work/rootfs" -c . | docker import - "$base"
    rm -rf "$work/rootfs"
fi
rm -f docker/wheelhouse/*.whl
"$python" -m pip wheel --quiet --wheel-dir docker/wheelhouse '.[fci]'
docker build --file docker/Dockerfile --build-arg BASE="$base" --tag tankguard:latest .
