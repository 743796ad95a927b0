# `docker compose -f docker/compose.yaml up`: the tankguard stack, one container per service.
# The robot-server is the zenoh hub; the others connect to it by service name. Endpoints come
# from the zenoh config files here, or from TANKGUARD_CONNECT / TANKGUARD_LISTEN.
# A real robot: TANKGUARD_BACKEND=fci TANKGUARD_ROBOT_IP=<the robot's FCI address>; see the
# README's "Real robots" (host network, a real-time kernel).
name: tankguard

x-service: &service
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: tankguard:latest
  volumes:
    - ./zenoh-hub.json5:/etc/tankguard/zenoh-hub.json5:ro
    - ./zenoh-client.json5:/etc/tankguard/zenoh-client.json5:ro
    - ../recordings:/data/recordings

services:
  robot-server:
    <<: *service
    command:
      - robot-server
      - --robot=${TANKGUARD_BACKEND:-sim}
      - --robot-ip=${TANKGUARD_ROBOT_IP:-}
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --mode=${TANKGUARD_MODE:-realtime}
      - --zenoh-config=/etc/tankguard/zenoh-hub.json5
      - --listen=${TANKGUARD_LISTEN:-tcp/0.0.0.0:7447}
      - --await=controller,recorder
    # libfranka's real-time thread (realtime = "enforce") needs SCHED_FIFO in the container.
    cap_add: [SYS_NICE]
    ulimits:
      rtprio: 99
      memlock: -1

  controller:
    <<: *service
    depends_on: [robot-server]
    command:
      - controller
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --zenoh-config=/etc/tankguard/zenoh-client.json5
      - --connect=${TANKGUARD_CONNECT:-tcp/robot-server:7447}
      # Containers are not pinned to CPUs: in real time the controller polls for each state,
      # as `tankguard up --no-pin` has it do (0 blocks at once; lock-step on a shared CPU).
      - --poll-us=${TANKGUARD_POLL_US:-2000}

  recorder:
    <<: *service
    depends_on: [robot-server]
    command:
      - recorder
      - --zenoh-config=/etc/tankguard/zenoh-client.json5
      - --connect=${TANKGUARD_CONNECT:-tcp/robot-server:7447}
      - --output=/data/recordings/compose.mcap
