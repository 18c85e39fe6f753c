"""The hard task pairs: ``MCBNav-v0``'s navigation task in denser, trapped layouts
(``MCBNavHard-v0``), with the floor filled (v1, v2), every start in clutter (v3) or fewer
shapes and starts closer still (v4), shorter tasks from v3's starts (v5) or v5's with
far goals left out (v6), each with its unseen family."""

from mani_skill.utils.registration import register_env

from .mcb_nav import MAX_EPISODE_STEPS, MCBNavEnv


@register_env("MCBNavHard-v0", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardEnv(MCBNavEnv):
    """
    **Task Description:**
    The navigation task of ``MCBNav-v0`` in a harder training family: two dividers split
    the arena into three strips, each divider open only at one narrow (0.5 m) passage;
    three U-shaped dead ends (0.7-0.8 m wide inside, 0.5-0.7 m deep: the robot can drive
    in and must turn on the spot to leave) and 29-39 scattered training shapes that may
    come within 5 cm of the dividers; starts and goals keep only 4 cm from obstacles
    (``SPAWN_MARGIN``). Most start/goal pairs are joined only through one or two narrow
    passages; dense clutter can cut a strip off, so the reachable region spans all three
    strips in most layouts and at least two in all.

    **Randomizations:** as ``MCBNav-v0``.

    **Success Conditions:** as ``MCBNav-v0``.

    **Calibration** (CPU, 2026-12-16):
    - ``python scripts/random_collisions.py --layouts 20 --steps 2000``: a uniformly
      random policy collides 0.0695 times per step here and 0.0832 on
      ``MCBNavHardUnseen-v0``, against 0.0423 and 0.0406 on ``MCBNav-v0`` and
      ``MCBNavUnseen-v0`` (1.64x and 2.05x: this family is short of the 2x aimed for;
      ``MCBNavHard-v1``, ``-v3`` and ``-v4`` meet it, ``MCBNavHard-v2`` comes close);
    - ``python scripts/train.py env_id=MCBNavHard-v0 method=scr seed=S total_steps=50000``:
      SCR first reaches 80 % SR on this family at 25,000-50,000 steps (39,700 on average)
      for 8 of seeds 0-9, and seeds 5 and 8 not within 50,000, against 10,000-17,500 on
      ``MCBNav-v0`` (seeds 0-9; aim: 25,000-40,000; hence 50,000-step runs on this pair).
      The runs are in docs/results.md.
    """

    LAYOUT_FAMILY = "hard"
    SPAWN_MARGIN = 0.04


@register_env("MCBNavHardUnseen-v0", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardUnseenEnv(MCBNavEnv):
    """
    **Task Description:**
    The unseen family of the hard pair: two dividers, each passable only through one
    short narrow corridor (0.5 m wide, 0.8-1.2 m long), three U-shaped dead ends and 44
    scattered unseen shapes (U-shapes, triangles, concave blobs, thin walls, posts), never
    used in training; spawns as in ``MCBNavHard-v0``.

    **Randomizations:** as ``MCBNav-v0``.

    **Success Conditions:** as ``MCBNav-v0``.
    """

    LAYOUT_FAMILY = "hard_unseen"
    SPAWN_MARGIN = 0.04


@register_env("MCBNavHard-v1", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardDenseEnv(MCBNavHardEnv):
    """
    **Task Description:**
    ``MCBNavHard-v0`` with its open floor filled: each layout keeps the dividers, traps and
    first 10 scattered shapes of the v0 layout of its seed (``DENSE_BASE_SHAPES``), turned
    by a quarter-turn of its own, then adds small crates (boxes 8-16 cm a side) until none
    fits or 40 are placed (31-40 in the calibration's layouts), each at least 0.38 m from
    every other edge (``DENSE_FILL_CLEARANCE``, more than the robot's 0.36 m) and clear of
    the passages and their mouths, so the robot can drive round every crate. A separate
    version, so that the runs on ``MCBNavHard-v0`` keep their scenes.

    **Randomizations:** as ``MCBNav-v0``.

    **Success Conditions:** as ``MCBNav-v0``.

    **Calibration** (CPU, 2026-12-17):
    - ``python scripts/random_collisions.py --layouts 20 --steps 2000``: a uniformly
      random policy collides 0.0883 times per step here and 0.0986 on
      ``MCBNavHardUnseen-v1``, 2.09x and 2.43x the MCBNav pair's 0.0423 and 0.0406
      (``MCBNavHard-v0``: 1.64x). Passable clutter large enough for the 36 beams to see
      at a distance falls short: crates 20-30 cm a side give 0.0730 (1.73x, 10 layouts).
    - ``python scripts/train.py env_id=MCBNavHard-v1 method=scr seed=S total_steps=50000``
      (seeds 0-2): SCR ends at 0.10-0.20 SR here, far from the 80 % aimed for at
      25,000-40,000 steps, so this pair meets only the random-policy aim (v0 only the
      other). The runs are in docs/results.md.
    """

    LAYOUT_FAMILY = "dense_hard"


@register_env("MCBNavHardUnseen-v1", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardDenseUnseenEnv(MCBNavHardUnseenEnv):
    """
    **Task Description:**
    The unseen family of the v1 hard pair: the dividers, corridors, traps and first 10
    scattered shapes of the ``MCBNavHardUnseen-v0`` layout of its seed, then small posts
    (unseen shapes) placed as ``MCBNavHard-v1`` places its crates; spawns as in
    ``MCBNavHard-v0``.

    **Randomizations:** as ``MCBNav-v0``.

    **Success Conditions:** as ``MCBNav-v0``.
    """

    LAYOUT_FAMILY = "dense_hard_unseen"


@register_env("MCBNavHard-v2", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardWideEnv(MCBNavHardDenseEnv):
    """
    **Task Description:**
    ``MCBNavHard-v1`` with wider gaps round its crates: each crate keeps at least 0.42 m
    from every other edge (``WIDE_FILL_CLEARANCE``) instead of 0.38 m, so fewer fit (23-31
    in the calibration's layouts, against v1's 31-40). The dividers, traps, first 10
    scattered shapes and quarter-turn are v1's. A separate version, so that the runs on
    ``MCBNavHard-v1`` keep their scenes.

    **Randomizations:** as ``MCBNav-v0``.

    **Success Conditions:** as ``MCBNav-v0``.

    **Calibration** (CPU, 2026-12-17):
    - ``python scripts/random_collisions.py --layouts 20 --steps 2000``: a uniformly
      random policy collides 0.0836 times per step here and 0.0893 on
      ``MCBNavHardUnseen-v2``, 1.98x and 2.20x the MCBNav pair's (v1: 2.09x and 2.43x).
    - ``python scripts/train.py env_id=MCBNavHard-v2 method=scr seed=S total_steps=100000``
      (seeds 0-2): SCR is at 0.24-0.36 SR at 50,000 steps and ends at 0.36-0.44 after
      100,000, never reaching 50 % (v1: 0.10-0.20 at 50,000). With its random-policy rate
      just below 2x, this pair meets neither aim. The runs are in docs/results.md.
    """

    LAYOUT_FAMILY = "wide_dense_hard"


@register_env("MCBNavHardUnseen-v2", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardWideUnseenEnv(MCBNavHardDenseUnseenEnv):
    """
    **Task Description:**
    The unseen family of the v2 hard pair: ``MCBNavHardUnseen-v1`` with each post at
    least 0.42 m from every other edge (``WIDE_FILL_CLEARANCE``).

    **Randomizations:** as ``MCBNav-v0``.

    **Success Conditions:** as ``MCBNav-v0``.
    """

    LAYOUT_FAMILY = "wide_dense_hard_unseen"


@register_env("MCBNavHard-v3", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardTightEnv(MCBNavHardEnv):
    """
    **Task Description:**
    ``MCBNavHard-v0``'s layouts with every episode starting in clutter: a start is drawn
    only where the footprint's gap to the nearest obstacle or wall edge is at most
    0.15 m (``START_GAP_MAX``; at least the 4 cm ``SPAWN_MARGIN``), about half of the
    collision-free spawn points. Goals are drawn as in ``MCBNav-v0``. A separate version,
    so that the runs on ``MCBNavHard-v0`` keep their starts.

    **Randomizations:** as ``MCBNav-v0``, with starts restricted as above.

    **Success Conditions:** as ``MCBNav-v0``.

    **Calibration** (CPU, 2026-12-17):
    - ``python scripts/random_collisions.py --layouts 20 --steps 2000``: a uniformly
      random policy collides 0.0866 times per step here and 0.0963 on
      ``MCBNavHardUnseen-v3``, 2.05x and 2.37x the MCBNav pair's 0.0423 and 0.0406
      (``MCBNavHard-v0``, the same layouts with starts anywhere: 1.64x and 2.05x). A random
      policy's episodes last about 12 steps, so its rate measures the clutter round the
      start.
    - ``python scripts/train.py env_id=MCBNavHard-v3 method=scr seed=S total_steps=50000``
      (seeds 0-9): SCR first reaches 80 % SR on this family at 35,000-50,000 steps for 6
      seeds (42,500 on average; 46,500 with the other 4 counted at 52,500), and seeds 1, 4,
      6 and 7 not within 50,000 (best 0.72-0.78); on ``MCBNavHard-v0`` 8 of the same seeds
      arrive, at 25,000-50,000 (42,250 with the other 2 counted at 52,500). Continued to
      80,000 steps (``total_steps=80000 resume=true``), all ten seeds arrive, at
      35,000-70,000 steps: 50,250 [43,500, 57,250] on average (95 % bootstrap interval
      over seeds), and 70 % SR at 37,000 [32,000, 41,512]. So this pair meets the
      random-policy aim and misses the 25,000-40,000-step aim at 80 % SR, every seed but
      0 and 3 arriving later. The runs are in docs/results.md.
    """

    START_GAP_MAX = 0.15


@register_env("MCBNavHardUnseen-v3", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardTightUnseenEnv(MCBNavHardUnseenEnv):
    """
    **Task Description:**
    The unseen family of the v3 hard pair: ``MCBNavHardUnseen-v0``'s layouts with starts
    restricted as in ``MCBNavHard-v3``.

    **Randomizations:** as ``MCBNavHard-v3``.

    **Success Conditions:** as ``MCBNav-v0``.
    """

    START_GAP_MAX = 0.15


@register_env("MCBNavHard-v4", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardSparseEnv(MCBNavHardEnv):
    """
    **Task Description:**
    Each layout keeps the dividers, passages, U-shaped dead ends and first 25 scattered
    shapes of the ``MCBNavHard-v0`` layout of its seed (``SPARSE_HARD_OBSTACLES``; v0
    places 29-39), turned by a quarter-turn of its own, and every episode starts close to
    an edge: a start is drawn only where the footprint's gap to the nearest obstacle or
    wall edge is at most 0.10 m (``START_GAP_MAX``; v3: 0.15 m). Goals are drawn as in
    ``MCBNav-v0``. A separate version, so that the runs on the other hard pairs keep
    their scenes.

    **Randomizations:** as ``MCBNav-v0``, with starts restricted as above.

    **Success Conditions:** as ``MCBNav-v0``.

    **Calibration** (CPU, 2026-12-17):
    - ``python scripts/random_collisions.py --layouts 20 --steps 2000``: a uniformly
      random policy collides 0.0868 times per step here and 0.0886 on
      ``MCBNavHardUnseen-v4``, 2.05x and 2.18x the MCBNav pair's 0.0423 and 0.0406. The
      same layouts with starts within 0.15 m give 1.97x (5 layouts), and 20 shapes with
      starts within 0.10 m 1.95x.
    - ``python scripts/train.py env_id=MCBNavHard-v4 method=scr seed=S total_steps=50000``
      (seeds 0-1): SCR ends at 0.30 and 0.32 SR (best 0.34 each) and never reaches 50 %;
      from 20,000 steps on, both runs are below all ten of SCR's on ``MCBNavHard-v3`` at
      every evaluation. So this pair meets the random-policy aim and misses the other by
      far. The runs are in docs/results.md.
    """

    LAYOUT_FAMILY = "sparse_hard"
    START_GAP_MAX = 0.10


@register_env("MCBNavHardUnseen-v4", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardSparseUnseenEnv(MCBNavHardUnseenEnv):
    """
    **Task Description:**
    The unseen family of the v4 hard pair: the dividers, corridors, dead ends and first 28
    scattered shapes of the ``MCBNavHardUnseen-v0`` layout of its seed
    (``SPARSE_HARD_UNSEEN_OBSTACLES``; v0 places up to 44), with starts restricted as in
    ``MCBNavHard-v4``.

    **Randomizations:** as ``MCBNavHard-v4``.

    **Success Conditions:** as ``MCBNav-v0``.
    """

    LAYOUT_FAMILY = "sparse_hard_unseen"
    START_GAP_MAX = 0.10


@register_env("MCBNavHard-v5", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardShortEnv(MCBNavHardTightEnv):
    """
    **Task Description:**
    ``MCBNavHard-v3`` with shorter tasks: the same layouts and the same starts in
    clutter (a footprint gap to the nearest edge of at most 0.15 m), with a goal at least
    2.0 m from the start (``MIN_START_GOAL_DISTANCE``; v3: 3.5 m). The random-policy
    rate measures the clutter round the start, so it stays v3's, while a task crosses
    fewer narrow passages: over 10 training layouts a start/goal pair lies 3.9 m apart on
    average (v3: 4.8 m), and its path must cross a divider for 79 % of the pairs (v3:
    87 %) and both dividers for 25 % (v3: 44 %). A separate version, so that the runs on
    the other hard pairs keep their tasks.

    **Randomizations:** as ``MCBNavHard-v3``, with goals nearer as above.

    **Success Conditions:** as ``MCBNav-v0``.

    **Calibration** (CPU, 2026-12-18):
    - ``python scripts/random_collisions.py MCBNavHard-v5 MCBNavHardUnseen-v5 --layouts 20
      --steps 2000``: a uniformly random policy collides 0.0869 times per step here and
      0.0961 on ``MCBNavHardUnseen-v5``, 2.05x and 2.37x the MCBNav pair's 0.0423 and
      0.0406 (v3: 0.0866 and 0.0963).
    - ``python scripts/train.py env_id=MCBNavHard-v5 method=scr seed=S total_steps=50000``
      (seeds 0-9): SCR first reaches 80 % SR on this family at 27,500-47,500 steps for 8
      seeds (38,438 on average; 41,250 with seeds 0 and 6, which never arrive, counted at
      52,500), 5 of them inside the 25,000-40,000 aimed for; the same seeds average 46,500
      on ``MCBNavHard-v3`` (4 censored) and on ``MCBNavHard-v0`` 42,250 (2 censored). So
      this pair meets the random-policy aim and misses the other on average by 1,250
      steps. Seeds 10-34, run later, give 41,071 over all 35 (9 censored), still above
      40,000. The runs are in docs/results.md.
    """

    MIN_START_GOAL_DISTANCE = 2.0


@register_env("MCBNavHardUnseen-v5", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardShortUnseenEnv(MCBNavHardTightUnseenEnv):
    """
    **Task Description:**
    The unseen family of the v5 hard pair: ``MCBNavHardUnseen-v3``'s layouts and starts,
    with goals at least 2.0 m from the start, as in ``MCBNavHard-v5``.

    **Randomizations:** as ``MCBNavHard-v5``.

    **Success Conditions:** as ``MCBNav-v0``.
    """

    MIN_START_GOAL_DISTANCE = 2.0


@register_env("MCBNavHard-v6", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardNearEnv(MCBNavHardShortEnv):
    """
    **Task Description:**
    ``MCBNavHard-v5`` with its far goals left out: the same layouts, the same starts in
    clutter (a footprint gap to the nearest edge of at most 0.15 m) and a goal 2.0-3.0 m
    from the start (``MAX_START_GOAL_DISTANCE``; v5: no upper bound). Over 10 training
    layouts (200 resets each) a start/goal pair lies 2.5 m apart on average, and its path
    must cross a divider for 64 % of the pairs and both dividers for 1 % (v5 by this
    count: 3.8 m, 79 % and 26 %; its docstring's figures come from another draw of
    tasks). A separate version, so that the runs on the other hard pairs keep their
    tasks.

    **Randomizations:** as ``MCBNavHard-v5``, with goals at most 3.0 m away.

    **Success Conditions:** as ``MCBNav-v0``.

    **Calibration** (CPU, 2026-12-25):
    - ``python scripts/random_collisions.py MCBNavHard-v6 MCBNavHardUnseen-v6 --layouts 20
      --steps 2000``: a uniformly random policy collides 0.0867 times per step here and
      0.0961 on ``MCBNavHardUnseen-v6``, 2.05x and 2.37x the MCBNav pair's 0.0423 and
      0.0406 (v5: 0.0869 and 0.0961).
    - ``python scripts/train.py env_id=MCBNavHard-v6 method=scr seed=S total_steps=50000``
      (seeds 0-9): SCR first reaches 80 % SR on this family at 20,000-45,000 steps for
      all ten seeds, 7 of them inside the 25,000-40,000 aimed for: 33,250 [28,500, 37,750]
      on average (95 % bootstrap interval over seeds), against 41,250 for the same seeds
      on ``MCBNavHard-v5`` (two censored; 42,750 measured) and 10,000-17,500 on
      ``MCBNav-v0``. So this pair meets both aims. The runs are in docs/results.md.
    """

    MAX_START_GOAL_DISTANCE = 3.0


@register_env("MCBNavHardUnseen-v6", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavHardNearUnseenEnv(MCBNavHardShortUnseenEnv):
    """
    **Task Description:**
    The unseen family of the v6 hard pair: ``MCBNavHardUnseen-v5``'s layouts and starts,
    with goals 2.0-3.0 m from the start, as in ``MCBNavHard-v6``.

    **Randomizations:** as ``MCBNavHard-v6``.

    **Success Conditions:** as ``MCBNav-v0``.
    """

    MAX_START_GOAL_DISTANCE = 3.0
