# One image for every tankguard service; compose.yaml picks the service by its command.
#
# BASE: python:3.11-slim from a container registry (the default), or, where none is reachable,
# a Debian minbase root with Python 3.11 made by debootstrap (docker/build-offline.sh). With
# wheels in docker/wheelhouse the project installs from them alone (--no-index: an offline
# robot PC), else from the package index.
ARG BASE=python:3.11-slim
FROM ${BASE}

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PATH=/opt/venv/bin:$PATH \
    MUJOCO_GL=egl TANKGUARD_CACHE=/cache

# pinocchio needs libgomp.so.1 and MuJoCo's offscreen renderer libEGL, which a minimal Debian
# (python:3.11-slim too) lacks; the offline root has them from debootstrap already.
RUN if ! ldconfig -p | grep -q libgomp.so.1; then \
        apt-get update && apt-get install -y --no-install-recommends libgomp1 libegl1 \
        && rm -rf /var/lib/apt/lists/*; \
    fi

WORKDIR /opt/tankguard
COPY pyproject.toml README.md ./
COPY src ./src
COPY docker/wheelhouse/ /wheelhouse/
RUN python3 -m venv /opt/venv \
    && if ls /wheelhouse/*.whl >/dev/null 2>&1; then \
        pip install --no-cache-dir --no-index --find-links /wheelhouse 'tankguard[fci]'; \
    else \
        pip install --no-cache-dir '.[fci]'; \
    fi \
    && rm -rf /wheelhouse \
    && python3 -c "import ctypes; ctypes.CDLL('libgomp.so.1'); import pinocchio, mujoco"

WORKDIR /data
ENTRYPOINT ["tankguard"]
