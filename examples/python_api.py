import testbench

result = testbench.run("kinematic-bicycle", "mpc-sloped", "overtake",
                       overrides=["mpc.N=20"], record=False)
result.times, result.signals["y"], result.signals["lead_x"]   # numpy arrays, one row per tick
result.blocks["mpc-sloped"].wall_times                        # per call, seconds
result.summary.min_clearance, result.summary.collision
result.ok, result.failure
print(result.summary.table())
