"""An independent float64 numpy computation of the binary classifier's updates (Goal-GAIL's
discriminator with its gradient penalty, PL-CGS's MLP without), for imitation/tests/reference.rs.

Reads a ReLU MLP with one output, the learning rate, the penalty weight lambda and a list of
steps (positive rows, negative rows, interpolation weights u), and for each step computes the
loss

    mean softplus(-D(pos)) + mean softplus(D(neg))
        + lambda mean_r (||grad_x D(x_hat_r)|| - 1)^2,   x_hat_r = u_r pos_r + (1 - u_r) neg_r,

its gradient with respect to every parameter by central finite differences of that function
(the input gradient itself is the exact product W_1 M_1 ... W_L of the ReLU network, computed
here from its definition), and one Adam step. Nothing here shares code with the Rust side: the
gradient is numerical, the Rust one hand-written.

usage: classifier_reference.py IN.json OUT.json
"""
import json
import sys

import numpy as np


def unflatten(sizes, flat):
    net, k = [], 0
    for d_in, d_out in zip(sizes[:-1], sizes[1:]):
        w = flat[k:k + d_in * d_out].reshape(d_in, d_out)
        k += d_in * d_out
        b = flat[k:k + d_out]
        k += d_out
        net.append((w, b))
    return net


def logits(net, x):
    for i, (w, b) in enumerate(net):
        x = x @ w + b
        if i + 1 < len(net):
            x = np.maximum(x, 0.0)
    return x[:, 0]


def input_gradient(net, x):
    """d D / d x per row: the product of the weights and the ReLU masks at x."""
    masks, h = [], x
    for w, b in net[:-1]:
        z = h @ w + b
        masks.append((z > 0).astype(np.float64))
        h = np.maximum(z, 0.0)
    g = np.tile(net[-1][0][:, 0], (x.shape[0], 1))
    for (w, _), m in zip(reversed(net[:-1]), reversed(masks)):
        g = (g * m) @ w.T
    return g


def softplus(x):
    return np.logaddexp(0.0, x)


def losses(net, pos, neg, u, lam):
    ce = np.mean(softplus(-logits(net, pos))) + np.mean(softplus(logits(net, neg)))
    pen = 0.0
    if lam > 0 and len(u) > 0:
        r = len(u)
        x_hat = u[:, None] * pos[:r] + (1.0 - u[:, None]) * neg[:r]
        g = input_gradient(net, x_hat)
        norm = np.sqrt((g * g).sum(axis=1) + 1e-12)
        pen = lam * np.mean((norm - 1.0) ** 2)
    return ce + pen, pen


def main():
    cfg = json.load(open(sys.argv[1]))
    sizes, lr, lam = cfg["sizes"], cfg["lr"], cfg["lambda"]
    flat = np.concatenate(
        [np.concatenate([np.array(l["weight"], np.float64), np.array(l["bias"], np.float64)])
         for l in cfg["layers"]])
    m, v, t = np.zeros_like(flat), np.zeros_like(flat), 0
    b1, b2, eps, h = 0.9, 0.999, 1e-8, 1e-6
    out = {"steps": []}
    for s in cfg["steps"]:
        d = sizes[0]
        pos = np.array(s["pos"], np.float64).reshape(-1, d)
        neg = np.array(s["neg"], np.float64).reshape(-1, d)
        u = np.array(s["u"], np.float64)
        loss, pen = losses(unflatten(sizes, flat), pos, neg, u, lam)
        grad = np.zeros_like(flat)
        for i in range(len(flat)):
            up, down = flat.copy(), flat.copy()
            up[i] += h
            down[i] -= h
            grad[i] = (losses(unflatten(sizes, up), pos, neg, u, lam)[0]
                       - losses(unflatten(sizes, down), pos, neg, u, lam)[0]) / (2 * h)
        acc_pos = float(np.mean(logits(unflatten(sizes, flat), pos) > 0))
        acc_neg = float(np.mean(logits(unflatten(sizes, flat), neg) < 0))
        out["steps"].append({"loss": float(loss), "penalty": float(pen), "grad": grad.tolist(),
                             "pos_acc": acc_pos, "neg_acc": acc_neg})
        t += 1
        m = b1 * m + (1 - b1) * grad
        v = b2 * v + (1 - b2) * grad * grad
        flat = flat - lr * (m / (1 - b1 ** t)) / (np.sqrt(v / (1 - b2 ** t)) + eps)
    out["params"] = flat.tolist()
    json.dump(out, open(sys.argv[2], "w"))


if __name__ == "__main__":
    main()
