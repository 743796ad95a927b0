# A real Panda over compose.yaml: `docker-compose -f docker/compose.yaml -f docker/compose.fci.yaml
# up` with TANKGUARD_ROBOT_IP set. libfranka's real-time thread (realtime = "enforce") needs
# SCHED_FIFO; a kernel without real-time support refuses the rtprio limit ("error setting rlimit
# type 14"), which is why the sim stack of compose.yaml does not ask for it. The robot's UDP
# must reach the container: see the README's "Real robots" (host network).
services:
  robot-server:
    command:
      - robot-server
      - --robot=fci
      - --robot-ip=${TANKGUARD_ROBOT_IP:?set TANKGUARD_ROBOT_IP to the robot's FCI address}
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --mode=realtime
      - --config=/etc/tankguard/tankguard.toml
      - --zenoh-config=/etc/tankguard/zenoh-hub.json5
      - --listen=${TANKGUARD_LISTEN:-tcp/0.0.0.0:7447}
      - --await=controller,recorder
    cap_add: [SYS_NICE]
    ulimits:
      rtprio: 99
      memlock: -1
