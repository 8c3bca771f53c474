"""Deep-RL baselines batched over independent seeds (a leading seed axis S in every tensor).

- :mod:`hebbrun.rl.batched_nets`: the building blocks: S networks' parameters in one
  (S, P) tensor, batched linear layers and MLPs with hand-written backward passes
  (no autograd), SB3's initialisations per seed, Adam with one step count per seed, per-seed
  gradient-norm clipping.
- :mod:`hebbrun.rl.actor_critic`: PPO's actor and critic over one parameter bank (one batched
  MLP over 2S rows when their hidden layers match).
- :mod:`hebbrun.rl.ppo`: :class:`~hebbrun.rl.ppo.BatchedPPO`, stable-baselines3's PPO for S
  seeds at once.
- :mod:`hebbrun.rl.sac`: :class:`~hebbrun.rl.sac.BatchedSAC`, stable-baselines3's SAC for S
  seeds at once.

Every random number comes from the seeds' counter-based streams (:class:`hebbrun.core.rng.BatchRNG`)
or from a per-seed ``torch.Generator`` (initial weights), and every operation acts on each
seed's slice alone, so seed ``s`` computes the same bits whether it runs alone or among any
batch-mates (one torch thread; see :mod:`hebbrun.rl.batched_nets` for the formulation).
"""
