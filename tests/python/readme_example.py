# The case study through the FMU in fmpy; the final values of a few outputs, by name.
import fmpy

outputs = ["ee.x", "ee.y", "rho", "vehicle.x", "tau_x"]
result = fmpy.simulate_fmu(
    "fmu/urvm.fmu",
    start_values={"scheme": "dexterous-strict"},  # a String parameter: the scheme's name
    output=outputs,
)
final = result[-1]
print(f"at t = {final['time']:g} s:")
for name in outputs:
    print(f"{name:>9} = {final[name]:.6g}")
