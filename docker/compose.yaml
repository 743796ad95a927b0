# `docker-compose -f docker/compose.yaml up` (Debian's docker-compose 1.29, and `docker compose`):
# the tankguard stack, one container per service, running the guarded peg-in-hole task.
#
# `plan` (one shot) plans the task and calibrates the tanks into the shared cache volume; the
# controller starts once it has, with TANKGUARD_LAW (guarded by default: the plan through the
# tanks; also hold, baseline, plan, monitor). The robot-server is the zenoh hub; the others
# connect to it by service name, and each one's healthcheck is its liveliness token on zenoh
# (`tankguard alive`). Endpoints come from the zenoh config files here, or from
# TANKGUARD_CONNECT / TANKGUARD_LISTEN. Without a container registry, docker/build-offline.sh
# builds the image first (`make compose-check` does, then runs this file 40 s and judges the
# recording). A real robot: docker/compose.fci.yaml over this file; see "Real robots".

x-service: &service
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: tankguard:latest
  volumes:
    - ./zenoh-hub.json5:/etc/tankguard/zenoh-hub.json5:ro
    - ./zenoh-client.json5:/etc/tankguard/zenoh-client.json5:ro
    - ./tankguard.toml:/etc/tankguard/tankguard.toml:ro
    - ../recordings:/data/recordings
    - tankguard-cache:/cache

services:
  plan:
    <<: *service
    command: [plan, --budget, /cache/budget.npz]
    restart: "no"

  robot-server:
    <<: *service
    command:
      - robot-server
      - --robot=${TANKGUARD_BACKEND:-sim}
      - --robot-ip=${TANKGUARD_ROBOT_IP:-}
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --mode=${TANKGUARD_MODE:-realtime}
      - --config=/etc/tankguard/tankguard.toml
      - --zenoh-config=/etc/tankguard/zenoh-hub.json5
      - --listen=${TANKGUARD_LISTEN:-tcp/0.0.0.0:7447}
      - --await=controller,recorder
    healthcheck:
      test: [CMD, tankguard, alive, robot-server, --connect=tcp/127.0.0.1:7447]
      interval: 5s
      timeout: 10s
      retries: 12

  controller:
    <<: *service
    depends_on:
      plan: {condition: service_completed_successfully}
      robot-server: {condition: service_started}
    command:
      - controller
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --zenoh-config=/etc/tankguard/zenoh-client.json5
      - --connect=${TANKGUARD_CONNECT:-tcp/robot-server:7447}
      - --law=${TANKGUARD_LAW:-guarded}
      - --budget=/cache/budget.npz
      # Containers are not pinned to CPUs: in real time the controller polls for each state,
      # as `tankguard up --no-pin` has it do (0 blocks at once; lock-step on a shared CPU).
      - --poll-us=${TANKGUARD_POLL_US:-2000}
    healthcheck:
      test: [CMD, tankguard, alive, controller, --connect=tcp/robot-server:7447]
      interval: 5s
      timeout: 10s
      retries: 12

  recorder:
    <<: *service
    depends_on: [robot-server]
    command:
      - recorder
      - --zenoh-config=/etc/tankguard/zenoh-client.json5
      - --connect=${TANKGUARD_CONNECT:-tcp/robot-server:7447}
      - --output=/data/recordings/compose.mcap
      - --overwrite
    healthcheck:
      test: [CMD, tankguard, alive, recorder, --connect=tcp/robot-server:7447]
      interval: 5s
      timeout: 10s
      retries: 12

  # Foxglove's live view (`tankguard view`), with the plan the controller plays overlaid:
  # `docker-compose -f docker/compose.yaml --profile view up`, then Foxglove at
  # ws://127.0.0.1:8765 (published on the host's loopback only). Not in compose.secure.yaml:
  # there the view would speak as the monitor, whose only grant is the liveliness tokens.
  view:
    <<: *service
    profiles: [view]
    depends_on:
      plan: {condition: service_completed_successfully}
      robot-server: {condition: service_started}
    command:
      - view
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --zenoh-config=/etc/tankguard/zenoh-client.json5
      - --connect=${TANKGUARD_CONNECT:-tcp/robot-server:7447}
      - --host=0.0.0.0
      - --port=8765
      - --plan-overlay
    ports:
      - "127.0.0.1:${TANKGUARD_VIEW_PORT:-8765}:8765"
    healthcheck:
      test: [CMD, tankguard, alive, view, --connect=tcp/robot-server:7447]
      interval: 5s
      timeout: 10s
      retries: 12

volumes:
  tankguard-cache:
