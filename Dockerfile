# uav-stca in a container. The daemon talks MAVLink over UDP/TCP, so run it on
# the host's network, with the site config mounted read-only:
#
#   docker build -t uav-stca .
#   docker run --rm --network host \
#       -v /etc/uav-stca:/etc/uav-stca:ro -v uav-stca-events:/var/lib/uav-stca \
#       uav-stca
#
# Try it with no drones and no config (two simulated drones on loopback):
#   docker run --rm uav-stca demo --duration 60 --no-dashboard --json

FROM python:3.12-slim AS build
WORKDIR /src
COPY pyproject.toml README.md constraints.txt ./
COPY daemon ./daemon
COPY alerts ./alerts
COPY sitl_scenarios ./sitl_scenarios
RUN pip wheel --no-cache-dir --wheel-dir /wheels -c constraints.txt .

# A virtual environment even in the image: uav-stca's import packages are called
# daemon and alerts, generic names that other distributions use too (python-daemon).
FROM python:3.12-slim
ENV PYTHONUNBUFFERED=1 PYTHONDONTWRITEBYTECODE=1 PATH=/opt/uav-stca/bin:$PATH
COPY --from=build /wheels /wheels
RUN python -m venv /opt/uav-stca \
    && /opt/uav-stca/bin/pip install --no-cache-dir --no-index --find-links /wheels \
       /wheels/uav_stca-*.whl \
    && rm -rf /wheels \
    && useradd --system --uid 10001 --user-group --no-create-home --home-dir /nonexistent --shell /usr/sbin/nologin stca \
    && install -d -o 10001 -g 10001 -m 0750 /var/lib/uav-stca
USER 10001:10001
WORKDIR /var/lib/uav-stca
ENTRYPOINT ["uav-stca"]
CMD ["run", "--config", "/etc/uav-stca/uav-stca.toml", "--no-dashboard"]
