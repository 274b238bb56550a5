"""``learned``: a camera controller learned by reinforcement learning, run for at most ten frames.

This module holds everything the controller is, so that the Gymnasium environment it was trained
in (``glowsim.gym``, a layer below this one) and the strategy that runs it share one definition:

- :func:`observe_frames`: a captured uint8 frame (3, H, W) → the policy's small uint8 frame
  (3, h, w), by area averaging (``torch.nn.functional.interpolate(mode="area")``) and rounding;
- :func:`apply_action`: the action rule, a **relative** move in the search space's unit box,
  ``x ← clip(x + max_step · clip(a, −1, 1), 0, 1)``;
- :class:`PolicyNet`: the network, a small CNN on the frame (divided by 255) beside an MLP on the
  options (the unit vector), and a linear head giving the mean action; the deterministic
  controller is ``clip(head, −1, 1)`` — what Stable-Baselines3's PPO ``predict(...,
  deterministic=True)`` answers for the same weights;
- :func:`load_policy`: the shipped weights (``assets/models/policy.pt``), verified against
  ``assets/models/manifest.json`` by sha256 before ``torch.load(weights_only=True)``.

The strategy (:class:`LearnedStrategy`) starts at the camera's defaults and, per view, captures a
frame, asks the policy for a move, applies it — at most ``MAX_FRAMES − 1`` = 9 times (never more
than the protocol's budget minus one) — and answers the options after the last move; the runner's
final frame at them is the tenth. That is exactly one episode of ``glowsim/CameraControl-v0`` with
its default budget of 10 frames: the first frame at the defaults, nine moves, the last frame
scored. The policy moves its own options (``policy_indices``); options of the protocol's search
space it was not trained on (gamma and white balance on ``paper``) stay at the defaults.
docs/learned-control.md gives the training and the results.
"""
from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any, ClassVar, Sequence

import numpy as np
import torch
from torch import nn

from glowsim.errors import UserError
from glowsim.paths import MODELS_DIR
from glowsim.strategies.base import Strategy, StrategyContext, StrategyResult
from glowsim.strategies.registry import STRATEGIES

#: Frames a view costs under ``learned``, the runner's final frame included.
MAX_FRAMES = 10
#: The kind and the file of the shipped policy (``glowsim.perception.weights`` format).
POLICY_KIND = "policy"
POLICY_FILE = "policy.pt"
#: Defaults of the policy's inputs and action (the environment's defaults too).
FRAME_SIZE = (64, 48)          # (width, height) of the policy's frame
MAX_STEP = 0.25                # largest move per frame, per unit coordinate


def default_policy_path() -> Path:
    return Path(MODELS_DIR) / POLICY_FILE


# -------------------------------------------------------------------------- inputs and actions
def observe_frames(frames: torch.Tensor, size: Sequence[int] = FRAME_SIZE) -> torch.Tensor:
    """uint8 (B, 3, H, W) or (3, H, W) frames → uint8 frames of ``size`` (width, height), by area
    averaging and rounding half to even; deterministic (one frame at a time, float32)."""
    t = torch.as_tensor(frames)
    single = t.ndim == 3
    if single:
        t = t[None]
    w, h = int(size[0]), int(size[1])
    out = torch.empty((t.shape[0], 3, h, w), dtype=torch.uint8)
    with torch.inference_mode():
        for i in range(t.shape[0]):        # one at a time: never a function of the batch
            f = t[i:i + 1].to("cpu", torch.float32)
            small = torch.nn.functional.interpolate(f, size=(h, w), mode="area")
            out[i:i + 1] = torch.round(small).clamp(0, 255).to(torch.uint8)
    return out[0] if single else out


def apply_action(x: np.ndarray, action: np.ndarray, max_step: float = MAX_STEP) -> np.ndarray:
    """The relative move: ``clip(x + max_step · clip(action, −1, 1), 0, 1)`` (float64)."""
    a = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)
    return np.clip(np.asarray(x, dtype=np.float64).reshape(-1) + float(max_step) * a, 0.0, 1.0)


# -------------------------------------------------------------------------------- the network
class PolicyEncoder(nn.Module):
    """Features of (frame, options): a small CNN on the frame (float, [0, 1]) and an MLP on the
    options, concatenated and mixed. ``frame_size`` is (width, height)."""

    def __init__(self, n_options: int, frame_size: Sequence[int] = FRAME_SIZE,
                 hidden: int = 128) -> None:
        super().__init__()
        w, h = int(frame_size[0]), int(frame_size[1])
        self.cnn = nn.Sequential(
            nn.Conv2d(3, 16, 5, stride=2, padding=2), nn.ReLU(),
            nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(32, 32, 3, stride=2, padding=1), nn.ReLU(),
            nn.Flatten())
        with torch.no_grad():
            flat = int(self.cnn(torch.zeros(1, 3, h, w)).shape[1])
        self.image = nn.Sequential(nn.Linear(flat, hidden), nn.ReLU())
        self.options = nn.Sequential(nn.Linear(n_options, 32), nn.ReLU())
        self.mix = nn.Sequential(nn.Linear(hidden + 32, hidden), nn.ReLU())
        self.features_dim = int(hidden)

    def forward(self, frame: torch.Tensor, options: torch.Tensor) -> torch.Tensor:
        return self.mix(torch.cat([self.image(self.cnn(frame)), self.options(options)], dim=1))


class PolicyNet(nn.Module):
    """The controller: :class:`PolicyEncoder` and a linear head, the mean action in [−1, 1]^n
    (clipped). ``config``: ``names`` (the search space's option names, in its order),
    ``frame_size`` (width, height), ``hidden``, ``max_step``."""

    #: the sha256 of the file it was loaded from (`load_policy`), None for one built in-process
    sha256: str | None = None

    def __init__(self, config: dict[str, Any]) -> None:
        super().__init__()
        self.config = dict(config)
        n = len(self.config["names"])
        self.encoder = PolicyEncoder(n, self.config.get("frame_size", FRAME_SIZE),
                                     int(self.config.get("hidden", 128)))
        self.head = nn.Linear(self.encoder.features_dim, n)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.config["names"])

    @property
    def frame_size(self) -> tuple[int, int]:
        w, h = self.config.get("frame_size", FRAME_SIZE)
        return int(w), int(h)

    @property
    def max_step(self) -> float:
        return float(self.config.get("max_step", MAX_STEP))

    def forward(self, frame: torch.Tensor, options: torch.Tensor) -> torch.Tensor:
        """Mean action (B, n) of float frames in [0, 1] (B, 3, h, w) and options (B, n)."""
        return self.head(self.encoder(frame, options))

    def act(self, small_frame: torch.Tensor, options: np.ndarray) -> np.ndarray:
        """The deterministic action of one uint8 policy frame (3, h, w) and unit options (n,)."""
        with torch.inference_mode():
            f = torch.as_tensor(small_frame)[None].float() / 255.0
            o = torch.as_tensor(np.asarray(options, dtype=np.float32).reshape(1, -1))
            return np.clip(self(f, o)[0].double().numpy(), -1.0, 1.0)


# ----------------------------------------------------------------------------------- weights
def load_policy(path: Path | str | None = None) -> PolicyNet:
    """The policy at ``path`` (default: the shipped ``assets/models/policy.pt``), verified by its
    sha256 against the manifest beside it (or the shipped one) before it is loaded; a UserError
    naming the file otherwise."""
    from glowsim.perception.weights import FORMAT, MANIFEST, read_manifest, sha256_file

    path = Path(path) if path is not None else default_policy_path()
    hint = ("train one with: python benchmarks/rl/train_policy.py (docs/learned-control.md), "
            "or restore the shipped one from git")
    if not path.is_file():
        raise UserError(f"policy weights {path} are missing", hint)
    digest = sha256_file(path)
    entries = [e for folder in dict.fromkeys([path.parent, Path(MODELS_DIR)])
               for e in read_manifest(folder)["files"].values() if isinstance(e, dict)]
    if not any(e.get("sha256") == digest and e.get("kind") == POLICY_KIND for e in entries):
        raise UserError(f"policy weights {path} match no {POLICY_KIND} entry of "
                        f"{path.parent / MANIFEST} or of the shipped manifest: damaged, or "
                        "weights from elsewhere", hint)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise UserError(f"policy weights {path} cannot be read ({type(exc).__name__})", hint) from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT or \
            payload.get("kind") != POLICY_KIND:
        raise UserError(f"{path} is not a glowsim policy weights file", hint)
    net = PolicyNet(payload["config"])
    try:
        net.load_state_dict(payload["state_dict"])
    except RuntimeError as exc:
        raise UserError(f"policy weights {path} do not fit this version's policy "
                        f"({str(exc).splitlines()[0]})", hint) from None
    net.sha256 = digest           # the file's digest, as verified: the run identity names it
    return net.eval()


_LOADED: dict[str, PolicyNet] = {}


def shipped_policy() -> PolicyNet:
    """The shipped policy, loaded once per process."""
    key = str(default_policy_path().resolve())
    if key not in _LOADED:
        _LOADED[key] = load_policy()
    return _LOADED[key]


def policy_indices(policy_names: Sequence[str], space_names: Sequence[str]) -> np.ndarray:
    """Where the policy's options lie in the protocol's search space (in the policy's order). A
    space with more options than the policy's (the `paper` protocol's 9 beside the policy's 7)
    keeps the others at the protocol's defaults, as they were while the policy was trained; a
    space that lacks one of the policy's options is a one-line error."""
    missing = [n for n in policy_names if n not in space_names]
    if missing:
        raise UserError(f"strategy 'learned': its policy moves the options "
                        f"{', '.join(policy_names)}; the protocol's search space "
                        f"({', '.join(space_names)}) lacks {', '.join(missing)}",
                        "use a protocol whose search space has them, e.g. paper or paper7")
    return np.array([list(space_names).index(n) for n in policy_names], dtype=np.intp)


# ---------------------------------------------------------------------------------- strategy
@STRATEGIES.register()
class LearnedStrategy(Strategy):
    name = "learned"
    description = ("learned: a PPO camera controller (glowsim.gym, trained on the general/lamp/dim "
                   "families) moving all options from each frame, <= 10 frames")
    #: The policy this strategy runs; None: the shipped one (tests set another).
    policy: ClassVar[PolicyNet | None] = None

    @classmethod
    def expected_frames(cls, settings: Any) -> int:
        return max(0, min(MAX_FRAMES, int(getattr(settings, "budget", MAX_FRAMES))) - 1)

    @classmethod
    def weights_identity(cls) -> dict[str, str]:
        """The policy's digest: the shipped file's sha256 (checked against its manifest here, so
        a missing or unlisted file is a one-line error before any item runs), or, for a policy
        set in the process, the sha256 of its parameters."""
        if cls.policy is not None:
            h = hashlib.sha256()
            for key, t in cls.policy.state_dict().items():
                h.update(key.encode() + b"\0" + t.detach().cpu().contiguous().numpy().tobytes())
            return {"policy_sha256": "in-process:" + h.hexdigest()}
        return {"policy_sha256": shipped_policy().sha256}

    def run(self, context: StrategyContext) -> StrategyResult:
        policy = type(self).policy or shipped_policy()
        names = tuple(context.space.names)
        moved = policy_indices(policy.names, names)
        moves = self.expected_frames(context.settings)
        x = np.array(context.defaults, dtype=np.float64)
        trace: list[float] = []
        for _ in range(moves):
            (frame,) = context.capture(x[None, :])
            a = policy.act(observe_frames(frame.cpu(), policy.frame_size), x[moved])
            x[moved] = apply_action(x[moved], a, policy.max_step)
            if "exposure" in names:       # the exposure held after each move, in option units
                j = names.index("exposure")
                lo, hi = float(context.space.lo[j]), float(context.space.hi[j])
                trace.append(lo + float(x[j]) * (hi - lo))
        report = getattr(context, "report", None)
        if report is not None:
            report(trace=trace)
        return StrategyResult(x=x, evaluations=moves,
                              notes=(f"{moves} policy moves; the final frame is the "
                                     f"{moves + 1}th",))
