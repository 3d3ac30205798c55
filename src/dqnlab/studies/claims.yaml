# The four studies' claims, each with what measures it in dqnlab and the rule of its verdict.
# `dqnlab studies --run` runs the grids and presets named here; `dqnlab studies` tabulates what they left.
#
# A claim: id, quote (the study's words or number), source (where it says so), grid + cell (a shipped grid and
# the labels of its trials, all seeds pooled) or preset (its seeds), metric + params (a function of one run folder,
# dqnlab.studies.metrics.METRICS), statistic over the seeds (iqm, mean or median; with its 95% bootstrap interval),
# target, rule (within: |statistic - target| <= tolerance; interval: the interval, widened by the tolerance, holds
# the target; at_least / at_most: statistic >= target - tolerance / <= target + tolerance), tolerance, and why: the
# measured reason, shown where the claim is not reproduced. Adding a cell is one line of flow-style YAML.
#
# Tolerances: CartPole's scores within 25 (5% of its 500-step cap); MountainCar's 002 score within 1.5 (about a
# quarter of "around 6", the most a game's speed earns; the flag is worth 10, so a cell that reaches the flag
# where 002's did not, or the reverse, is 10 off); Acrobot's within 15 (15 steps of -1); 002's stop episodes are
# one training each, so the question is whether 002's episode lies within the spread of ours: the 95% interval of
# the median over seeds, widened by about a quarter of 002's number.

studies:
  - study: "000"
    title: "Hello DeepQ: Stick a Network in the Q-learning algorithm"
    claims:
      # value_pattern is 1 for a run with 000's four phases, else 0; its mean is the share of seeds that show it.
      # 000: "The results are mixed it doesn't always seem to find a good strategy but when it does, I recognize
      # an interesting pattern": reproduced when at least one seed in three shows it.
      - {id: pattern, quote: "Initially, the algorithm is very good at predicting the value ... the sudden spike ... a brief moment of confusion but after a while it learns the correct action", source: "Some Results", grid: study0, cell: {network: study0-heads}, metric: value_pattern, statistic: mean, target: 0.33, rule: at_least, why: "measured 2026-12-16, 10 seeds of 20k env steps: the behaviour shows it on every seed (a first spike to 54-124 steps at episodes 21-34, then episodes as short as 12-22 steps within the next 10, then a median of 150-200 steps over the last 20 episodes, 200 on 7 seeds), but the value errors do not: the mean relative error of the first 20 episodes is 0.48-0.61 (the rule asks at most 0.5: 3 seeds pass), and within 20 episodes after the spike it peaks at 0.76-1.82 times that, short of the rule's 2 times on every seed, so no seed shows the moment of confusion in its values"}

  - study: "001"
    title: "Deep QWOP Learning"
    claims:
      # "pressing the same keys": the most common of the 9 key combinations that differ holds a majority of an
      # episode's actions (001's action variability over its 16 indices counts J and N apart).
      # Each claim twice: keys held for the whole action (the preset) and tapped (001 pressed keys through
      # PyAutoGUI, so its J may have been a tap): grid study1 measures which of the two reproduces 001.
      - {id: one-action-by-300-held, quote: "the Deep Q Learning agent learned to start pressing the same keys around episode 300", source: "Results, Figure 11", grid: study1, cell: {keys: held}, metric: dominant_action_share, params: {first: 301, last: 400}, target: 0.5, rule: at_least}
      - {id: one-action-by-300-of-16-held, quote: "the Deep Q Learning agent learned to start pressing the same keys around episode 300", source: "Results, Figure 11 (its count: the 16 indices)", grid: study1, cell: {keys: held}, metric: dominant_action_share, params: {first: 301, last: 400, over: actions}, target: 0.5, rule: at_least}
      - {id: j-by-500-held, quote: "around episode 500, the key combination pressed converged to “J”", source: "Results", grid: study1, cell: {keys: held}, metric: top_action_share, params: {action: J, first: 501, last: 1000}, target: 0.5, rule: at_least}
      - {id: survive-500-held, quote: "after 500 episodes, the agent was able to stay alive consistently through the 500 timesteps in each episode", source: "Results, Figure 13", grid: study1, cell: {keys: held}, metric: cap_share, params: {cap: 500, first: 501, last: 1000}, target: 0.5, rule: at_least}
      - {id: one-action-by-300-tapped, quote: "the Deep Q Learning agent learned to start pressing the same keys around episode 300", source: "Results, Figure 11", grid: study1, cell: {keys: tapped}, metric: dominant_action_share, params: {first: 301, last: 400}, target: 0.5, rule: at_least}
      - {id: one-action-by-300-of-16-tapped, quote: "the Deep Q Learning agent learned to start pressing the same keys around episode 300", source: "Results, Figure 11 (its count: the 16 indices)", grid: study1, cell: {keys: tapped}, metric: dominant_action_share, params: {first: 301, last: 400, over: actions}, target: 0.5, rule: at_least}
      - {id: j-by-500-tapped, quote: "around episode 500, the key combination pressed converged to “J”", source: "Results", grid: study1, cell: {keys: tapped}, metric: top_action_share, params: {action: J, first: 501, last: 1000}, target: 0.5, rule: at_least}
      - {id: survive-500-tapped, quote: "after 500 episodes, the agent was able to stay alive consistently through the 500 timesteps in each episode", source: "Results, Figure 13", grid: study1, cell: {keys: tapped}, metric: cap_share, params: {cap: 500, first: 501, last: 1000}, target: 0.5, rule: at_least}
  - study: "002"
    title: "Assessing Deep Q-Learning Models Through OpenAI Gym"
    claims:
      - {id: cartpole-a, quote: "CartPole A: 38.1", source: Table 1, grid: study2, cell: {game: CartPole-v1, net.name: study2-a}, metric: final_score, target: 38.1, rule: within, tolerance: 25}
      - {id: cartpole-b, quote: "CartPole B: 500", source: Table 1, grid: study2, cell: {game: CartPole-v1, net.name: study2-b}, metric: final_score, target: 500, rule: within, tolerance: 25, why: "measured 2026-12-13 before the presets were corrected (epsilon /1.0005, a relu first layer; benchmarks/RESULTS.md, grid study2): no seed held 500 for 20 episodes in a row within 1,000 episodes: B reached 500 in single episodes (23 times on seed 0) but its last greedy policy ends near 137"}
      - {id: cartpole-c, quote: "CartPole C: 500", source: Table 1, grid: study2, cell: {game: CartPole-v1, net.name: study2-c}, metric: final_score, target: 500, rule: within, tolerance: 25, why: "the text's network C, with dropout 0.2 after every layer, collapsed to a constant action (9.6) on every seed (measured 2026-12-13, before the presets were corrected); 002's code ran C without dropout"}
      - {id: mountaincar-a, quote: "MountainCar A: 13.79", source: Table 1, grid: study2, cell: {game: MountainCar-v0, net.name: study2-a}, metric: final_score, target: 13.79, rule: within, tolerance: 1.5}
      - {id: mountaincar-b, quote: "MountainCar B: 13.29", source: Table 1, grid: study2, cell: {game: MountainCar-v0, net.name: study2-b}, metric: final_score, target: 13.29, rule: within, tolerance: 1.5}
      - {id: mountaincar-c, quote: "MountainCar C: 1.78", source: Table 1, grid: study2, cell: {game: MountainCar-v0, net.name: study2-c}, metric: final_score, target: 1.78, rule: within, tolerance: 1.5, why: "C reached the flag on some seeds and not on others (measured 2026-12-13 on the old mean-speed score, before the presets were corrected: 14.23 on one seed, 1.67 and 1.82 on two): 002's 1.78 is one training that did not"}
      - {id: acrobot-a, quote: "Acrobot A: -94", source: Table 1, grid: study2, cell: {game: Acrobot-v1, net.name: study2-a}, metric: final_score, target: -94, rule: within, tolerance: 15, why: "before the presets were corrected, no seed held better than -130 for 20 episodes (measured 2026-12-13), so each ran its 1,000 episodes and was scored on its last policy, not a good one"}
      - {id: acrobot-b, quote: "Acrobot B: -161", source: Table 1, grid: study2, cell: {game: Acrobot-v1, net.name: study2-b}, metric: final_score, target: -161, rule: within, tolerance: 15, why: "before the presets were corrected, no seed held better than -130 for 20 episodes (measured 2026-12-13), so each ran its 1,000 episodes and was scored on its last policy, not a good one"}
      - {id: acrobot-c, quote: "Acrobot C: -385", source: Table 1, grid: study2, cell: {game: Acrobot-v1, net.name: study2-c}, metric: final_score, target: -385, rule: within, tolerance: 15, why: "the text's dropout network C collapsed to a constant action (-500) on every seed (measured 2026-12-13, before the presets were corrected)"}
      # stopped: 1 where the run's stop (20 wins in a row) fired, else 0; its mean is the share of seeds that stopped
      - {id: cartpole-a-never-stops, quote: "network A ... used all 1000 epochs of training but there was no amount of further training that would've allowed it to converge", source: "Results, Figure 11", grid: study2, cell: {game: CartPole-v1, net.name: study2-a}, metric: stopped, statistic: mean, target: 0, rule: at_most, tolerance: 0.34}
      - {id: cartpole-b-stop, quote: "network B and C are able to converge to a final solution after approximately 100 and 250 steps respectively (B: ~100)", source: "Results, Figure 12", grid: study2, cell: {game: CartPole-v1, net.name: study2-b}, metric: stop_episode, statistic: median, target: 100, rule: interval, tolerance: 25}
      - {id: cartpole-c-stop, quote: "network B and C are able to converge to a final solution after approximately 100 and 250 steps respectively (C: ~250)", source: "Results, Figure 13", grid: study2, cell: {game: CartPole-v1, net.name: study2-c}, metric: stop_episode, statistic: median, target: 250, rule: interval, tolerance: 60}
      - {id: mountaincar-a-stop, quote: "It also took much more time to find a solution, approximately 175 games", source: "Results, Figure 14", grid: study2, cell: {game: MountainCar-v0, net.name: study2-a}, metric: stop_episode, statistic: median, target: 175, rule: interval, tolerance: 45}
      - {id: mountaincar-b-stop, quote: "Network B ... converged quite quickly at about 65 games", source: "Results, Figure 15", grid: study2, cell: {game: MountainCar-v0, net.name: study2-b}, metric: stop_episode, statistic: median, target: 65, rule: interval, tolerance: 16}
      - {id: mountaincar-c-never-stops, quote: "the deepest network, network C was unable to converge to a solution", source: "Results, Figure 16", grid: study2, cell: {game: MountainCar-v0, net.name: study2-c}, metric: stopped, statistic: mean, target: 0, rule: at_most, tolerance: 0.34}
      - {id: acrobot-a-stop, quote: "Network A was able to do this in 126 epochs", source: "Results, Figure 23", grid: study2, cell: {game: Acrobot-v1, net.name: study2-a}, metric: stop_episode, statistic: median, target: 126, rule: interval, tolerance: 32}
      - {id: acrobot-b-stop, quote: "Network B was able to reach the conditions set in 177 epochs", source: "Results, Figure 24", grid: study2, cell: {game: Acrobot-v1, net.name: study2-b}, metric: stop_episode, statistic: median, target: 177, rule: interval, tolerance: 44}
      # 002's second Acrobot experiment (at least -100 for 20 episodes, 1,000 episodes), its own grid row
      - {id: acrobot-strict-a, quote: "Network A: -108.7 (at least -100 for 20 epochs)", source: "Results, second Acrobot experiment", grid: study2, cell: {game: Acrobot-v1-strict, net.name: study2-a}, metric: final_score, target: -108.7, rule: within, tolerance: 15}
      - {id: acrobot-strict-b, quote: "Network B: -100.2 (at least -100 for 20 epochs)", source: "Results, second Acrobot experiment", grid: study2, cell: {game: Acrobot-v1-strict, net.name: study2-b}, metric: final_score, target: -100.2, rule: within, tolerance: 15}
      - {id: acrobot-strict-c, quote: "Network C: -97 (at least -100 for 20 epochs)", source: "Results, second Acrobot experiment", grid: study2, cell: {game: Acrobot-v1-strict, net.name: study2-c}, metric: final_score, target: -97, rule: within, tolerance: 15}
      # the same cells under 002's code's protocol (grid study2code; its Acrobot stop is the second experiment's)
      - {id: code-cartpole-a, quote: "CartPole A: 38.1", source: "Table 1, on 002's code", grid: study2code, cell: {game: CartPole-v1, net.name: study2code-a}, metric: final_score, target: 38.1, rule: within, tolerance: 25}
      - {id: code-cartpole-b, quote: "CartPole B: 500", source: "Table 1, on 002's code", grid: study2code, cell: {game: CartPole-v1, net.name: study2code-b}, metric: final_score, target: 500, rule: within, tolerance: 25}
      - {id: code-cartpole-c, quote: "CartPole C: 500", source: "Table 1, on 002's code", grid: study2code, cell: {game: CartPole-v1, net.name: study2code-c}, metric: final_score, target: 500, rule: within, tolerance: 25}
      - {id: code-mountaincar-a, quote: "MountainCar A: 13.79", source: "Table 1, on 002's code", grid: study2code, cell: {game: MountainCar-v0, net.name: study2code-a}, metric: final_score, target: 13.79, rule: within, tolerance: 1.5}
      - {id: code-mountaincar-b, quote: "MountainCar B: 13.29", source: "Table 1, on 002's code", grid: study2code, cell: {game: MountainCar-v0, net.name: study2code-b}, metric: final_score, target: 13.29, rule: within, tolerance: 1.5}
      - {id: code-mountaincar-c, quote: "MountainCar C: 1.78", source: "Table 1, on 002's code", grid: study2code, cell: {game: MountainCar-v0, net.name: study2code-c}, metric: final_score, target: 1.78, rule: within, tolerance: 1.5}
      - {id: code-acrobot-a, quote: "Network A: -108.7 (at least -100 for 20 epochs)", source: "second Acrobot experiment, on 002's code", grid: study2code, cell: {game: Acrobot-v1, net.name: study2code-a}, metric: final_score, target: -108.7, rule: within, tolerance: 15}
      - {id: code-acrobot-b, quote: "Network B: -100.2 (at least -100 for 20 epochs)", source: "second Acrobot experiment, on 002's code", grid: study2code, cell: {game: Acrobot-v1, net.name: study2code-b}, metric: final_score, target: -100.2, rule: within, tolerance: 15}
      - {id: code-acrobot-c, quote: "Network C: -97 (at least -100 for 20 epochs)", source: "second Acrobot experiment, on 002's code", grid: study2code, cell: {game: Acrobot-v1, net.name: study2code-c}, metric: final_score, target: -97, rule: within, tolerance: 15}
      - {id: code-cartpole-b-stop, quote: "network B and C are able to converge to a final solution after approximately 100 and 250 steps respectively (B: ~100)", source: "Results, Figure 12, on 002's code", grid: study2code, cell: {game: CartPole-v1, net.name: study2code-b}, metric: stop_episode, statistic: median, target: 100, rule: interval, tolerance: 25}
      - {id: code-cartpole-c-stop, quote: "network B and C are able to converge to a final solution after approximately 100 and 250 steps respectively (C: ~250)", source: "Results, Figure 13, on 002's code", grid: study2code, cell: {game: CartPole-v1, net.name: study2code-c}, metric: stop_episode, statistic: median, target: 250, rule: interval, tolerance: 60}

  - study: "003"
    title: "Path Planning Amidst Moving Obstacles"
    claims:
      - {id: rise-140, quote: "For the first 140 episodes ... the overall reward is increasing during the first 140 episodes", source: "Results, Figure 4", preset: study3-crowdnav, metric: return_rise, params: {early: [1, 40], late: [101, 140]}, target: 0, rule: at_least}
      # "several": at least 2
      - {id: goal-sometimes, quote: "On several episodes, it has also reached the goal state and is awarded with a big reward", source: "Results", preset: study3-crowdnav, metric: goal_episodes, params: {first: 1, last: 140}, target: 2, rule: at_least, why: "measured 2026-12-16, 3 seeds of 1,000 episodes (11.2k-11.7k env steps): 1 goal in the first 140 episodes of seed 1, none on seeds 0 and 2, and 0-3 goals in all 1,000 episodes. At 1 m/s with turns of at most 0.3 rad/s (a 3.3 m turning radius) every fixed policy collides within about 11 steps, 2.5-2.7 m from its start, in 300 seeded episodes (benchmarks/RESULTS.md, Study 003: fixed policies): driving straight reaches the goal in 4.3% of episodes, uniform random turns in 0.7%, so an epsilon-greedy agent finds the +500 about once in 140 episodes, not several times"}
      - {id: collapse-180, quote: "the average rewards received suddenly drop after the first 140 episodes and continue to be around -180", source: "Results, Figure 4", preset: study3-crowdnav, metric: window_mean_return, params: {first: 141}, target: -180, rule: within, tolerance: 40, why: "measured 2026-12-16, 3 seeds: no drop; the mean return after episode 140 is -132 to -137 on every seed, against -137 to -167 over the first 40 episodes, and the best 20-episode window comes late (episodes 455, 763, 902). The room at 1 m/s ends almost every episode in a collision from the first episode on (fixed policies return -115 to -200), so there is no earlier success to collapse from: the return moves within the fixed policies' range, and the agent learns to turn the way 003's (0.3 - w) x 15 pays most, as turning at -0.3 rad/s is the best fixed policy (-115)"}
      # Not deviating much from the start, read with 003's -180: the per-step reward (0.3 - w) x 15 is never
      # negative, so an episode that returns about -180 is the -200 collision after a few steps, not a robot that
      # waits out the time limit. Measured as the mean episode time after episode 140, which at 1 m/s is the
      # path's length in metres: at most 4 s is at most half the 8 m to the goal.
      - {id: stays-near-start, quote: "after 140 episodes, we observed that the turtlebot doesn't deviate much from the starting position", source: "Results", preset: study3-crowdnav, metric: window_mean, params: {column: time, first: 141}, target: 4, rule: at_most}
