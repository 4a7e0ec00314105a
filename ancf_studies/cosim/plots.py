"""Figures of a speed-loop run: setpoint and speed, torque, deflection over the whole run."""
import numpy as np

from ancf_model.control import speed_controller
from ancf_model.cosim.loops import controller_kwargs, revolution_mean

PANELS = {
    "SliderCrank": ("crank_speed", "crank_angle", "rod_midpoint_deflection", "rod midpoint deflection [mm]"),
    "SpinUp": ("hub_speed", "hub_angle", "tip_transverse_deflection", "tip deflection (hub frame) [mm]"),
}


def setpoint_of(controller, t):
    law = speed_controller(**controller_kwargs(controller)).setpoint
    return None if law is None else np.array([law(x) for x in t])


def loop_figure(path, result, plant="SliderCrank", controller=None, title="", others=()):
    """Setpoint, speed (and its mean over the last revolution), torque and deflection against time.
    ``others``: (label, result) pairs drawn thin over the first (e.g. the monolithic reference)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    speed, angle, deflection, label = PANELS[plant]
    t = result["time"]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    sp = setpoint_of(controller, t)
    ax = axes[0]
    ax.plot(t, result[f"{plant}.{speed}"], lw=0.4, color="0.6", label=f"{speed} (instantaneous)")
    if plant == "SliderCrank":
        ax.plot(t, revolution_mean(t, result[f"{plant}.{angle}"]), lw=1.4, color="C0",
                label="mean over the last revolution")
    if sp is not None:
        ax.plot(t, sp, "k--", lw=1.0, label="setpoint")
        ax.fill_between(t, 0.99 * sp, 1.01 * sp, color="k", alpha=0.12, lw=0, label="setpoint +-1 %")
    for name, other in others:
        ax.plot(other["time"], other[f"{plant}.{speed}"], lw=0.6, label=name)
    ax.set_ylabel("speed [rad/s]")
    ax.legend(fontsize=7, loc="lower right")
    axes[1].plot(t, result["SpeedController.torque"], lw=0.6, color="C3")
    axes[1].set_ylabel("torque [N m]")
    axes[2].plot(t, 1e3 * result[f"{plant}.{deflection}"], lw=0.5, color="C2")
    axes[2].set_ylabel(label)
    axes[2].set_xlabel("time [s]")
    for a in axes:
        a.grid(alpha=0.3)
    axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
