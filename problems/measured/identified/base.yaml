# identified by synth identify from hammer.uff: modes by LSCF/LSFD, intervals and gamma as in identify.json
base:
  ranges:
  - mass:
      min: 13.306022179429716
      max: 16.53456343815092
    damping:
      min: 239.19565150799198
      max: 381.1236654147362
    stiffness:
      min: 32564.745139272225
      max: 42548.801060435006
  uncertainty_factor: 1.1285891408967028
