# The secure profile over compose.yaml: mutual TLS on every link and the robot-server's access
# control (README, "Security"). Make the certificates first, then start both files:
#   tankguard certs docker/certs
#   docker compose -f docker/compose.yaml -f docker/compose.secure.yaml up
# Each service is given the CA's certificate and its own certificate and key as secrets, under
# /run/secrets, and nothing of the others'; the CA's key never enters a container.

x-ca: &ca
  source: tankguard_ca
  target: ca.crt

services:
  robot-server:
    command:
      - robot-server
      - --robot=${TANKGUARD_BACKEND:-sim}
      - --robot-ip=${TANKGUARD_ROBOT_IP:-}
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --mode=${TANKGUARD_MODE:-realtime}
      - --zenoh-config=/etc/tankguard/zenoh-hub.json5
      - --listen=tls/0.0.0.0:7447
      - --secure=/run/secrets
      - --await=controller,recorder
    secrets:
      - *ca
      - {source: robot_server_crt, target: robot-server.crt}
      - {source: robot_server_key, target: robot-server.key}

  controller:
    command:
      - controller
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --zenoh-config=/etc/tankguard/zenoh-client.json5
      - --connect=tls/robot-server:7447
      - --secure=/run/secrets
    secrets:
      - *ca
      - {source: controller_crt, target: controller.crt}
      - {source: controller_key, target: controller.key}

  recorder:
    command:
      - recorder
      - --zenoh-config=/etc/tankguard/zenoh-client.json5
      - --connect=tls/robot-server:7447
      - --secure=/run/secrets
      - --output=/data/recordings/compose.mcap
    secrets:
      - *ca
      - {source: recorder_crt, target: recorder.crt}
      - {source: recorder_key, target: recorder.key}

secrets:
  tankguard_ca: {file: ./certs/ca.crt}
  robot_server_crt: {file: ./certs/robot-server.crt}
  robot_server_key: {file: ./certs/robot-server.key}
  controller_crt: {file: ./certs/controller.crt}
  controller_key: {file: ./certs/controller.key}
  recorder_crt: {file: ./certs/recorder.crt}
  recorder_key: {file: ./certs/recorder.key}
