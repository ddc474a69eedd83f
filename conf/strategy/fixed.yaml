# Servo straight to the goal view, no switching (single-view IBVS baseline).
name: fixed
