"""stable-baselines3's DDPG with the same update and less overhead per gradient step.

On these 2-core CPUs one SB3 gradient step of DDPG (batch 64, [256, 256]) costs more in
per-operation overhead than in arithmetic (profile of 1500 steps on segment 2: single-tensor
Adam 35 % of the time, switching the networks between train and eval mode 8 %, the per-tensor
soft target update 7 %). :class:`FastDDPG` computes exactly DDPG's update (TD3 with one
critic, no target smoothing, policy delay 1) with:

- Adam's fused CPU kernel (``fused=True``: one kernel for all parameters, same maths);
- no train/eval mode switching, which does nothing for networks without batch norm or dropout
  (checked when the model is built; otherwise SB3's switching is kept);
- the soft target update as two ``torch._foreach_lerp_`` calls over cached parameter lists
  (``target <- target + tau (online - target)``, SB3's ``polyak_update``);
- the actor's gradient taken with ``torch.autograd.grad`` with respect to the actor's
  parameters only (SB3's ``backward`` also fills the critic's gradients, which are then
  discarded);
- DDPG's zero-variance target-policy noise (a ``normal_(0, 0)`` draw per step) left out.

Run one torch thread per training process (``torch.set_num_threads(1)``, as ``rl-sweep``
does) and two processes side by side on two cores. ``benchmarks/bench_rl.py`` measures the
speed-up against an unmodified SB3 DDPG on the same environment.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.td3.policies import TD3Policy
from torch.nn import functional as F

_STATEFUL = (th.nn.modules.batchnorm._BatchNorm, th.nn.Dropout)


class FastTD3Policy(TD3Policy):
    """TD3/DDPG policy whose train/eval switch is skipped when no module depends on it."""

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        self._mode_matters = any(isinstance(m, _STATEFUL) for m in self.modules())

    def set_training_mode(self, mode: bool) -> None:
        if self._mode_matters:
            super().set_training_mode(mode)


class FastDDPG(DDPG):
    """DDPG (stable-baselines3) with the per-step overheads of the module docstring removed.

    Accepts DDPG's arguments; ``policy`` must be ``"MlpPolicy"`` (mapped to
    :class:`FastTD3Policy`) and the optimiser is Adam with ``fused=True`` unless
    ``policy_kwargs["optimizer_kwargs"]`` says otherwise.
    """

    policy_aliases = {**DDPG.policy_aliases, "MlpPolicy": FastTD3Policy}

    def __init__(self, policy="MlpPolicy", env=None, **kwargs) -> None:
        policy_kwargs = dict(kwargs.pop("policy_kwargs", None) or {})
        policy_kwargs.setdefault("optimizer_kwargs", {"fused": True})
        super().__init__(policy, env, policy_kwargs=policy_kwargs, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        self._actor_params = list(self.actor.parameters())
        self._pairs = [
            (list(self.critic_target.parameters()), list(self.critic.parameters())),
            (list(self.actor_target.parameters()), self._actor_params),
        ]

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        actor_losses, critic_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            discounts = data.discounts if data.discounts is not None else self.gamma
            with th.no_grad():
                next_q = self.critic_target.q1_forward(data.next_observations, self.actor_target(data.next_observations))
                target_q = data.rewards + (1 - data.dones) * discounts * next_q
            critic_loss = F.mse_loss(self.critic.q1_forward(data.observations, data.actions), target_q)
            self.critic.optimizer.zero_grad(set_to_none=True)
            critic_loss.backward()
            self.critic.optimizer.step()
            critic_losses.append(critic_loss.item())

            actor_loss = -self.critic.q1_forward(data.observations, self.actor(data.observations)).mean()
            grads = th.autograd.grad(actor_loss, self._actor_params)
            for p, g in zip(self._actor_params, grads):
                p.grad = g
            self.actor.optimizer.step()
            actor_losses.append(actor_loss.item())
            with th.no_grad():
                for target, online in self._pairs:
                    th._foreach_lerp_(target, online, self.tau)  # type: ignore[arg-type]  # Parameters are Tensors
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/actor_loss", float(np.mean(actor_losses)))
        self.logger.record("train/critic_loss", float(np.mean(critic_losses)))
