#!/usr/bin/env bash
# Regenerate the README pictures docs/img/rerun_episode.png (an evaluation episode) and
# docs/img/rerun_training_k3.png (a training episode under K = 3) with the headless viewer.
#
# Needs the project's venv and, for rendering without a display,
#   apt-get update && apt-get install -y xvfb xauth mesa-vulkan-drivers
# Run from the repository root: bash scripts/render_pictures.sh   (a few minutes on 2 cores)
set -euo pipefail

run=$(mktemp -d)
# 2,000 steps, K = 3: random actions until learning_starts (1,000), then the learning policy
python scripts/train.py method=custom collision_budget=3 total_steps=2000 eval_every=1000 \
    eval_episodes=3 record_eval_episodes=1 record_train_episodes=3 hydra.run.dir="$run"

# The recordings' own layout, with the side panels collapsed, a camera over the arena and
# the time cursor at the episode's end (the whole trail and every event in view).
python - "$run/pictures.rbl" <<'EOF'
import sys

import rerun.blueprint as rrb

from mcb_maniskill.recording import APPLICATION_ID, default_blueprint

plots = default_blueprint().root_container.contents[1]
eye = rrb.EyeControls3D(position=[0.0, -6.0, 8.0], look_target=[0.0, -0.4, 0.0], eye_up=[0, 0, 1])
rrb.Blueprint(
    rrb.Horizontal(rrb.Spatial3DView(name="scene", origin="world", eye_controls=eye), plots,
                   column_shares=[3, 2]),
    rrb.TimePanel(timeline="step", state="collapsed", play_state="following"),
    rrb.SelectionPanel(state="collapsed"),
    rrb.BlueprintPanel(state="collapsed"),
).save(APPLICATION_ID, sys.argv[1])
EOF

shoot() {  # shoot RECORDING PNG: the viewer's screenshot, scaled to 1600 x 1000 pixels.
    # The window (1600 x 1000 points) renders at 3200 x 2000 pixels; the virtual screen is
    # more than twice that, so its pointer (at the screen centre) lies outside the window
    # and hovers over nothing: no tooltip.
    WGPU_BACKEND=vulkan xvfb-run -a -s "-screen 0 7000x4400x24" \
        rerun "$1" "$run/pictures.rbl" --window-size 1600x1000 --screenshot-to "$run/shot.png"
    python -c "import sys; from PIL import Image; \
Image.open(sys.argv[1]).convert('RGB').resize((1600, 1000), Image.LANCZOS).save(sys.argv[2])" \
        "$run/shot.png" "$2"
}
# the first evaluation episode of the last checkpoint
shoot "$run/recordings/step0002000/MCBNav-v0_ep000.rrd" docs/img/rerun_episode.png
# the last recorded training episode (the third after step 1,000; it ends at 3 collisions)
shoot "$(ls "$run"/recordings/train/*.rrd | tail -n 1)" docs/img/rerun_training_k3.png
rm -rf "$run"
