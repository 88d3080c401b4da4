# The paper's scenario with a longer camera delay, from Python: simulated, certified, plotted.
import matplotlib.pyplot as plt
import mskstab

run = mskstab.simulate(overrides=["controller.delay=0.5", "scenario.t_final=4"])
print(run.outcome)                    # status, t_s(1 mm) [s], peak tension [N], final error [m]
roots = mskstab.roots(run.config)     # certified roots of the linearisation at the target
print(f"linearisation {roots.verdict}, abscissa {roots.spectral_abscissa:.3f} 1/s")

fig, ax = plt.subplots(1, 2, figsize=(10, 4))
ax[0].plot(run.x[:, 0], run.x[:, 1])  # end-point path, x: (n, 2) [m]
ax[1].plot(run.t, run.alpha)          # the six tensions, alpha: (n, 6) [N], over t: (n,) [s]
fig.savefig("simulate.png")
run.save("out/simulate")              # trajectory.csv and summary.json, as `mskstab simulate`

try:
    mskstab.simulate({"controller": {"delay": -1}})
except mskstab.InputError as e:       # a ValueError carrying the command line's message
    print(e)
