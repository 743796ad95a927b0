# The demo's chest over compose.yaml: `docker-compose -f docker/compose.yaml -f
# docker/compose.human.yaml up`. A clamped chest stands in the arm's path late in the approach,
# as in `make demo`'s collision: the plan service places it for the plan (a robot-server TOML in
# the cache volume, `tankguard plan --human-config`), and the robot-server starts once it has.
services:
  plan:
    command: [plan, --budget, /cache/budget.npz, --human-config, /cache/human.toml]

  robot-server:
    depends_on:
      plan: {condition: service_completed_successfully}
    command:
      - robot-server
      - --robot-name=${TANKGUARD_ROBOT_NAME:-panda}
      - --mode=${TANKGUARD_MODE:-realtime}
      - --config=/cache/human.toml
      - --zenoh-config=/etc/tankguard/zenoh-hub.json5
      - --listen=${TANKGUARD_LISTEN:-tcp/0.0.0.0:7447}
      - --await=controller,recorder
