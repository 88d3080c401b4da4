# The paper's scenario with a longer camera delay, from Python: simulated, certified, mapped, plotted.
import matplotlib.pyplot as plt
import mskstab

run = mskstab.simulate(delay=0.5, t_final=4)  # shortcuts for --set controller.delay=0.5 scenario.t_final=4
print(run.outcome)                    # status, t_s(1 mm) [s], peak tension [N], final error [m]
print(mskstab.roots(run.config))      # certified roots at the target: verdict, abscissa [1/s], margin [s]
lk = mskstab.lk_map(run.config)       # the LK conditions (26)-(27) over the workspace
g = lk.grid("delta")                  # on its grid: g.x (nx,), g.y (ny,) [m], g.values (ny, nx), NaN outside

fig, ax = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
ax[0].plot(run.x[:, 0], run.x[:, 1])  # end-point path, x: (n, 2) [m]
ax[0].set(xlabel="x [m]", ylabel="y [m]", aspect="equal")
mesh = ax[1].pcolormesh(g.x, g.y, g.values, cmap="RdBu")
fig.colorbar(mesh, ax=ax[1], label="delta = min(c26, c27) [N/m]")
fig.savefig("simulate.png")
run.save("out/simulate")              # trajectory.csv and summary.json, as `mskstab simulate`

try:
    mskstab.simulate(delay=-1)
except mskstab.InputError as e:       # a ValueError carrying the command line's message
    print(e)
