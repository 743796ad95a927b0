# The secure profile over compose.yaml: mutual TLS on every link and the robot-server's access
# control (README, "Security"). Make the certificates first, then start both files:
#   tankguard certs docker/certs
#   docker compose -f docker/compose.yaml -f docker/compose.secure.yaml up
# Each service is given the CA's certificate and its own certificate and key as secrets, under
# /run/secrets, and nothing of the others'; the CA's key never enters a container. Each also
# holds the monitor's certificate, whose only grant is to watch liveliness tokens: its
# healthcheck (`tankguard alive`) speaks as the monitor over TLS.

x-ca: &ca
  source: tankguard_ca
  target: ca.crt
x-monitor-crt: &monitor_crt
  source: monitor_crt
  target: monitor.crt
x-monitor-key: &monitor_key
  source: monitor_key
  target: monitor.key

services:
  robot-server:
    healthcheck:
      test: [CMD, tankguard, alive, robot-server, --connect=tls/127.0.0.1:7447, --secure=/run/secrets]
    command:
      - robot-server
      - --robot=${TANKGUARD_BACKEND:-sim}
      - --robot-ip=${TANKGUARD_ROBOT_IP:-}
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --mode=${TANKGUARD_MODE:-realtime}
      - --config=/etc/tankguard/tankguard.toml
      - --zenoh-config=/etc/tankguard/zenoh-hub.json5
      - --listen=tls/0.0.0.0:7447
      - --secure=/run/secrets
      - --await=controller,recorder
    secrets:
      - *ca
      - {source: robot_server_crt, target: robot-server.crt}
      - {source: robot_server_key, target: robot-server.key}
      - *monitor_crt
      - *monitor_key

  controller:
    healthcheck:
      test: [CMD, tankguard, alive, controller, --connect=tls/robot-server:7447, --secure=/run/secrets]
    command:
      - controller
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --zenoh-config=/etc/tankguard/zenoh-client.json5
      - --connect=tls/robot-server:7447
      - --secure=/run/secrets
      - --law=${TANKGUARD_LAW:-guarded}
      - --budget=/cache/budget.npz
      - --poll-us=${TANKGUARD_POLL_US:-2000}
    secrets:
      - *ca
      - {source: controller_crt, target: controller.crt}
      - {source: controller_key, target: controller.key}
      - *monitor_crt
      - *monitor_key

  recorder:
    healthcheck:
      test: [CMD, tankguard, alive, recorder, --connect=tls/robot-server:7447, --secure=/run/secrets]
    command:
      - recorder
      - --zenoh-config=/etc/tankguard/zenoh-client.json5
      - --connect=tls/robot-server:7447
      - --secure=/run/secrets
      - --output=/data/recordings/compose.mcap
      - --overwrite
    secrets:
      - *ca
      - {source: recorder_crt, target: recorder.crt}
      - {source: recorder_key, target: recorder.key}
      - *monitor_crt
      - *monitor_key

secrets:
  tankguard_ca: {file: ./certs/ca.crt}
  robot_server_crt: {file: ./certs/robot-server.crt}
  robot_server_key: {file: ./certs/robot-server.key}
  controller_crt: {file: ./certs/controller.crt}
  controller_key: {file: ./certs/controller.key}
  recorder_crt: {file: ./certs/recorder.crt}
  recorder_key: {file: ./certs/recorder.key}
  monitor_crt: {file: ./certs/monitor.crt}
  monitor_key: {file: ./certs/monitor.key}
