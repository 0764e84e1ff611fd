"""Who plays a deep learner's rollouts: this process (:class:`InlineActor`) or a child process
that plays the next rollout while this one takes the gradient steps (:class:`ProcessActor`).

Both play the same way (:func:`play`) on the same environment with a copy of the network taken
when the rollout starts, so for the same order of starts and finishes they produce the same
rollouts bit for bit (``tests/test_actor_process.py``). The order is the learner's choice
(``act_ahead`` of :class:`~deepcsrl.learn.config.DeepConfig`): play, then learn from it (the
classic loop), or start the next rollout, learn from the previous ones meanwhile, then collect
it — which only a process actor turns into two cores' work.

While a process actor plays, the parent's environment is not stepped: its ``state`` and
``elapsed`` are brought up to date at every :meth:`ProcessActor.finish`, its generator at
:meth:`ProcessActor.sync` (what a checkpoint reads).
"""

from __future__ import annotations

import copy
import logging
import os
import signal

import torch
from torch import nn

from deepcsrl.envs.batched import BatchedProductEnv
from deepcsrl.learn.rollout import Rollout, epsilon_greedy_rollout, tabulated
from deepcsrl.processes import Parcel

ROLLOUT_FIELDS = tuple(Rollout.__dataclass_fields__)
log = logging.getLogger(__name__)


def usable_cores() -> int:
    """CPU cores this process may run on (its affinity where the OS has one, e.g. a container's
    or ``taskset``'s limit; else all of the machine's)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def use_process_actor(actor_process: bool | None, act_ahead: bool, device: torch.device,
                      cores: int | None = None) -> bool:
    """Whether a deep run plays its rollouts in a child process. ``actor_process`` True or
    False decides; None decides by the machine: yes when acting ahead (the only order in which
    acting and learning overlap), on the CPU, with at least two ``cores`` (default
    :func:`usable_cores`). Either actor computes the same run, so this only decides its speed."""
    if actor_process is not None:
        return actor_process
    if not act_ahead or torch.device(device).type != "cpu":
        return False
    cores = usable_cores() if cores is None else cores
    chosen = cores >= 2
    log.info("act_ahead: playing rollouts %s (%d usable CPU cores; agent.actor_process=true or "
             "false decides instead)", "in a child process" if chosen else "in this process",
             cores)
    return chosen


def play(env: BatchedProductEnv, network: nn.Module, epsilon: float, steps: int,
         repeat_mu: float) -> Rollout:
    """``steps`` steps of ε-greedy (εz-greedy with ``repeat_mu`` > 0) play of every play of
    ``env`` with a fixed ``network``. Where the product has no more states than the rollout has
    steps, the Q-values and greedy actions of every state come from one forward
    (:func:`~deepcsrl.learn.rollout.tabulated`), cheaper than ``steps`` small ones."""
    acting = tabulated(network, env) if env.num_states <= env.num_envs * steps else network
    return epsilon_greedy_rollout(env, acting, epsilon, steps, torch.float32, repeat_mu)


class InlineActor:
    """Plays in this process, at :meth:`start`."""

    def __init__(self, env: BatchedProductEnv) -> None:
        self.env, self.played = env, None

    def start(self, network: nn.Module, epsilon: float, steps: int, repeat_mu: float) -> None:
        self.played = play(self.env, network, epsilon, steps, repeat_mu)

    def finish(self) -> Rollout:
        played, self.played = self.played, None
        return played

    def sync(self) -> None:
        """Nothing to do: the environment is this process's."""

    def close(self) -> None:
        self.played = None


def _serve(connection, parcel: Parcel, network: nn.Module, threads: int) -> None:
    """The child's loop: play when asked, into shared tensors sent back once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    torch.set_num_threads(threads)
    env: BatchedProductEnv = parcel.open()
    shared: dict[str, torch.Tensor] | None = None
    while True:
        message = connection.recv()
        if message is None:
            return
        if message[0] == "generator":
            connection.send(env.generator.get_state())
            continue
        _, epsilon, steps, repeat_mu, discounts = message
        if discounts != env.discounts:  # the learner's discount curriculum moved on
            env.set_discounts(discounts)
        played = play(env, network, epsilon, steps, repeat_mu)
        fields = {name: getattr(played, name) for name in ROLLOUT_FIELDS}
        fields.update(env_state=env.state, env_elapsed=env.elapsed)
        if shared is None:  # first rollout: hand the shared tensors over once
            shared = {name: value.clone().share_memory_() for name, value in fields.items()}
            connection.send(shared)
        else:
            for name, value in fields.items():
                shared[name].copy_(value)
            connection.send("played")


class ProcessActor:
    """Plays in a child process (spawned, on the CPU) while the parent learns.

    :meth:`start` copies the network's weights into the child's copy (shared memory) and asks for
    a rollout; :meth:`finish` waits for it and returns a copy. The child holds the environment's
    dynamic state from the start on (the parent's ``env`` as it was, generator included).
    """

    def __init__(self, env: BatchedProductEnv, network: nn.Module) -> None:
        if env.device.type != "cpu":
            raise ValueError(f"actor_process=true plays in another CPU process; the env is on "
                             f"{env.device} (use actor_process=false there)")
        self.env = env
        self.network = copy.deepcopy(network).requires_grad_(False).share_memory()
        context = torch.multiprocessing.get_context("spawn")
        self.connection, child = context.Pipe()
        self.parcel = Parcel(env)  # the env by value, through a file (deepcsrl.processes)
        self.process = context.Process(target=_serve, daemon=True, name="deepcsrl-actor",
                                       args=(child, self.parcel, self.network,
                                             torch.get_num_threads()))
        self.process.start()
        child.close()
        self.shared: dict[str, torch.Tensor] | None = None
        self.playing = False

    def start(self, network: nn.Module, epsilon: float, steps: int, repeat_mu: float) -> None:
        with torch.no_grad():
            for mine, theirs in zip(self.network.parameters(), network.parameters()):
                mine.copy_(theirs)
        self._send(("play", epsilon, steps, repeat_mu, self.env.discounts))
        self.playing = True

    def finish(self) -> Rollout:
        reply = self._receive()
        self.playing = False
        if self.shared is None:
            self.shared = reply
        played = {name: value.clone() for name, value in self.shared.items()}
        self.env.state = played.pop("env_state")
        self.env.elapsed.copy_(played.pop("env_elapsed"))
        return Rollout(**played)

    def sync(self) -> None:
        """Bring the parent's environment generator up to date (between rollouts)."""
        if self.playing:
            raise RuntimeError("sync() while a rollout is being played: finish() first")
        self._send(("generator",))
        self.env.generator.set_state(self._receive())

    def _send(self, message) -> None:
        try:
            self.connection.send(message)
        except OSError:
            self._died()

    def _receive(self):
        try:
            return self.connection.recv()
        except (EOFError, OSError):
            self._died()

    def _died(self):
        self.process.join(timeout=1)
        raise RuntimeError(f"the actor process died (exit code {self.process.exitcode}); the "
                           "last checkpoint is intact") from None

    def close(self) -> None:
        if self.process.is_alive():
            try:
                if self.playing:
                    self.connection.recv()
                self.connection.send(None)
            except (BrokenPipeError, EOFError, OSError):
                pass
            self.process.join(timeout=10)
            if self.process.is_alive():
                self.process.terminate()
        self.connection.close()
        self.parcel.remove()
