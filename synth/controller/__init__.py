"""The controller file: the one reader and the one writer of controller.json (:mod:`synth.controller.file`).

Its sections: the design (:mod:`synth.controller.design`), the sampled controller
(:mod:`synth.controller.discrete`), what of them differs from the design's own
(:mod:`synth.controller.differences`), and the bounds on what is read (:mod:`synth.controller.file_bounds`).
"""
