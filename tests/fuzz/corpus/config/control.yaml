control: {controller: pure-pursuit, tension_m: 2.286}
scene: {runner_spacing_m: 1.2}
