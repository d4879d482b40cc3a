"""An independent float64 numpy computation of DDPG updates, for imitation/tests/reference.rs.

Reads the networks, normaliser statistics, settings and batches the Rust test wrote, runs the
same sequence of DDPG updates (critic: mean squared Bellman error against the clipped target of
the target networks, one Adam step; actor: -mean Q(o, g, pi) + action_l2 mean (pi / max_u)^2
through the just-updated critic, one Adam step), and writes the losses and final parameters.
With "bc" in the input, the actor's loss is DDPGfD's: rl_weight times DDPG's, plus weight times
the sum of (pi - a_demo)^2 over the demo rows (rows first.. of each batch) whose demo action the
updated critic prefers to pi (the Q-filter, when q_filter is set).
Backpropagation is written out by hand: nothing here shares code with the Rust side.

usage: ddpg_reference.py IN.json OUT.json
"""
import json
import sys

import numpy as np


def layers(params):
    return [(np.array(p["weight"], dtype=np.float64).reshape(p["d_in"], p["d_out"]),
             np.array(p["bias"], dtype=np.float64)) for p in params]


def forward(net, x):
    """Returns the output and the per-layer inputs and pre-activations (for backprop)."""
    cache = []
    for i, (w, b) in enumerate(net):
        z = x @ w + b
        cache.append((x, z))
        x = np.maximum(z, 0.0) if i + 1 < len(net) else z
    return x, cache


def backward(net, cache, grad_out):
    """Gradients of the parameters, and of the input, given d(loss)/d(output)."""
    grads = [None] * len(net)
    g = grad_out
    for i in reversed(range(len(net))):
        x, z = cache[i]
        if i + 1 < len(net):
            g = g * (z > 0)
        w, _ = net[i]
        grads[i] = (x.T @ g, g.sum(axis=0))
        g = g @ w.T
    return grads, g


class Adam:
    """Adam with bias correction, one state per parameter array."""

    def __init__(self, net, lr, b1=0.9, b2=0.999, eps=1e-8):
        self.lr, self.b1, self.b2, self.eps, self.t = lr, b1, b2, eps, 0
        self.m = [np.zeros_like(p) for layer in net for p in layer]
        self.v = [np.zeros_like(p) for layer in net for p in layer]

    def step(self, net, grads):
        self.t += 1
        params = [p for layer in net for p in layer]
        flat = [g for layer in grads for g in layer]
        new = []
        for k, (p, g) in enumerate(zip(params, flat)):
            self.m[k] = self.b1 * self.m[k] + (1 - self.b1) * g
            self.v[k] = self.b2 * self.v[k] + (1 - self.b2) * g * g
            mh = self.m[k] / (1 - self.b1 ** self.t)
            vh = self.v[k] / (1 - self.b2 ** self.t)
            new.append(p - self.lr * mh / (np.sqrt(vh) + self.eps))
        return [(new[2 * i], new[2 * i + 1]) for i in range(len(net))]


def main():
    cfg = json.load(open(sys.argv[1]))
    actor, critic = layers(cfg["actor"]), layers(cfg["critic"])
    actor_t, critic_t = layers(cfg["actor_target"]), layers(cfg["critic_target"])
    o_mean, o_std = np.array(cfg["o_mean"]), np.array(cfg["o_std"])
    g_mean, g_std = np.array(cfg["g_mean"]), np.array(cfg["g_std"])
    clip_obs, norm_clip, max_u = cfg["clip_obs"], cfg["norm_clip"], cfg["max_u"]
    gamma, lo, hi, l2 = cfg["gamma"], cfg["clip_lo"], cfg["clip_hi"], cfg["action_l2"]
    actor_opt, critic_opt = Adam(actor, cfg["actor_lr"]), Adam(critic, cfg["critic_lr"])
    bc = cfg.get("bc")
    rl_w = bc["rl_weight"] if bc else 1.0

    def inputs(o, g):
        o = np.clip((np.clip(o, -clip_obs, clip_obs) - o_mean) / o_std, -norm_clip, norm_clip)
        g = np.clip((np.clip(g, -clip_obs, clip_obs) - g_mean) / g_std, -norm_clip, norm_clip)
        return np.concatenate([o, g], axis=1)

    def policy(net, x):
        out, cache = forward(net, x)
        return max_u * np.tanh(out), out, cache

    losses = []
    for b in cfg["batches"]:
        n = b["n"]
        o = np.array(b["obs"]).reshape(n, -1)
        o2 = np.array(b["next_obs"]).reshape(n, -1)
        g = np.array(b["goals"]).reshape(n, -1)
        a = np.array(b["actions"]).reshape(n, -1)
        r = np.array(b["rewards"]).reshape(n, 1)
        x, x2 = inputs(o, g), inputs(o2, g)
        # Critic.
        a2, _, _ = policy(actor_t, x2)
        q2, _ = forward(critic_t, np.concatenate([x2, a2 / max_u], axis=1))
        y = np.clip(r + gamma * q2, lo, hi)
        q, cache = forward(critic, np.concatenate([x, a / max_u], axis=1))
        critic_loss = np.mean((q - y) ** 2)
        grads, _ = backward(critic, cache, 2.0 * (q - y) / n)
        critic = critic_opt.step(critic, grads)
        # Actor, through the updated critic.
        pi, pre, acache = policy(actor, x)
        ci = np.concatenate([x, pi / max_u], axis=1)
        qpi, ccache = forward(critic, ci)
        ad = pi.shape[1]
        actor_loss = rl_w * (-np.mean(qpi) + l2 * np.mean((pi / max_u) ** 2))
        _, d_ci = backward(critic, ccache, -rl_w * np.ones_like(qpi) / n)
        d_pi = d_ci[:, -ad:] / max_u + rl_w * l2 * 2.0 * pi / (max_u ** 2) / (n * ad)
        extra = {}
        if bc:
            f = bc["first"]
            q_demo, _ = forward(critic, np.concatenate([x[f:], a[f:] / max_u], axis=1))
            keep = (q_demo > qpi[f:]).astype(np.float64) if bc["q_filter"] else np.ones_like(q_demo)
            err = pi[f:] - a[f:]
            bc_loss = float(np.sum(keep * err ** 2))
            actor_loss += bc["weight"] * bc_loss
            d_pi[f:] += bc["weight"] * 2.0 * err * keep
            extra = {"bc_loss": bc_loss, "q_filter_pass": float(np.mean(keep))}
        d_pre = d_pi * max_u * (1.0 - np.tanh(pre) ** 2)
        agrads, _ = backward(actor, acache, d_pre)
        actor = actor_opt.step(actor, agrads)
        losses.append({"critic_loss": float(critic_loss), "actor_loss": float(actor_loss),
                       "mean_q": float(np.mean(q)), **extra})

    def dump(net):
        return [{"weight": w.ravel().tolist(), "bias": b.tolist()} for w, b in net]

    json.dump({"losses": losses, "actor": dump(actor), "critic": dump(critic)}, open(sys.argv[2], "w"))


if __name__ == "__main__":
    main()
