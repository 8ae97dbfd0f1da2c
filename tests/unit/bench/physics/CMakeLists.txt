# bench/physics: the stiff and extreme sweep's quick size; the bench runs the whole sweep.
# nlohmann_json comes with membrane::protocol (a public dependency).
membrane_test(physics_stability_test SOURCES stability_sweep_test.cpp LIBS membrane::physics_bench LABELS stability)
# Odeint's fixed-step peers of bench work-precision (issue 16 §1).
membrane_test(physics_odeint_peers_test SOURCES odeint_fixed_step_test.cpp LIBS membrane::physics_bench LABELS unit)
