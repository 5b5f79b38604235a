"""Section 3 of the report: the open loop at the trim amplitude against ES, hawkmoth
(fig:open_loop_comparison)."""

from hoverfmu.cosim.hover.metrics import cycle_mean
from hoverfmu.fmus.common.physics import trim_rate_amplitude
from hoverfmu.fmus.common.species import species_parameters

from .report import pyplot, thin


def section_open_loop(report):
    """3: hawkmoth over 10 s, open loop at the trim amplitude (ES with K = 0) against ES, z and the cycle mean
    of w in one figure."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5))
    finals = {}
    frequency = species_parameters("hawkmoth")["f"]
    controllers = ("open-loop", "es")
    runs = report.runs([report.scenario(controller=controller, t_end=10.0) for controller in controllers])
    for controller, colour, (result, summary) in zip(controllers, ("r", "b"), runs):
        t = result.column("time")
        finals[controller] = summary["final_z"]
        axes[0].plot(*thin(t, result.column("z")), colour, lw=0.8, label=controller)
        axes[1].plot(*thin(t, cycle_mean(t, result.column("w"), frequency)), colour, lw=0.8)
    axes[0].set_ylabel("z [m]")
    axes[1].set_ylabel("w [m/s], cycle mean")
    axes[1].set_xlabel("t [s]")
    axes[0].legend()
    fig.tight_layout()
    report.add("3. Open loop at the trim amplitude vs ES (fig:open_loop_comparison)",
               report.figure("open_loop.png", fig),
               f"Hawkmoth, w0 = 0.2 m/s. Open loop = ES with K = 0 at a = sqrt(2 g / kL) = "
               f"{trim_rate_amplitude(species_parameters('hawkmoth')['kL']):.1f} rad/s. After 10 s the open loop has "
               f"drifted to z = {finals['open-loop']:.2f} m (a slow descent, as in the paper's figure) while ES holds "
               f"z = {finals['es']:.4f} m.")
