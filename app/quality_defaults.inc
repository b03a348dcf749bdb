// The shipped trade tables (trephine calibrate on the development machine, 2026-12-21).
R"json({
 "format": "trephine-quality-tables",
 "machine": {
  "renderer": "shipped defaults",
  "build": "measured on the development machine (Debian 12, 2 cores, Mesa llvmpipe)"
 },
 "tables": [
  {
   "component": "skull.fvr",
   "converged_db": 60.0,
   "fixed_ms": 10.633307000000002,
   "pixels": 27648.0,
   "points": [
    {
     "cost_ms": 302.739893,
     "error_db": 46.63275063857671,
     "knobs": {
      "jitter": 0.0,
      "sample_mm": 0.25
     },
     "label": "0.25 mm"
    },
    {
     "cost_ms": 306.712077,
     "error_db": 46.8270936021706,
     "knobs": {
      "jitter": 1.0,
      "sample_mm": 0.25
     },
     "label": "0.25 mm, jittered"
    },
    {
     "cost_ms": 159.568875,
     "error_db": 41.910480237356666,
     "knobs": {
      "jitter": 0.0,
      "sample_mm": 0.5
     },
     "label": "0.50 mm"
    },
    {
     "cost_ms": 164.186618,
     "error_db": 42.17009569675965,
     "knobs": {
      "jitter": 1.0,
      "sample_mm": 0.5
     },
     "label": "0.50 mm, jittered"
    },
    {
     "cost_ms": 86.997698,
     "error_db": 35.869397881566826,
     "knobs": {
      "jitter": 0.0,
      "sample_mm": 1.0
     },
     "label": "1.00 mm"
    },
    {
     "cost_ms": 87.522748,
     "error_db": 35.77507105884551,
     "knobs": {
      "jitter": 1.0,
      "sample_mm": 1.0
     },
     "label": "1.00 mm, jittered"
    },
    {
     "cost_ms": 59.552915,
     "error_db": 31.45643397766541,
     "knobs": {
      "jitter": 0.0,
      "sample_mm": 1.5
     },
     "label": "1.50 mm"
    },
    {
     "cost_ms": 62.561104,
     "error_db": 32.246166874047695,
     "knobs": {
      "jitter": 1.0,
      "sample_mm": 1.5
     },
     "label": "1.50 mm, jittered"
    },
    {
     "cost_ms": 47.966852,
     "error_db": 27.53406293572842,
     "knobs": {
      "jitter": 0.0,
      "sample_mm": 2.0
     },
     "label": "2.00 mm"
    },
    {
     "cost_ms": 49.329136,
     "error_db": 27.571070914889443,
     "knobs": {
      "jitter": 1.0,
      "sample_mm": 2.0
     },
     "label": "2.00 mm, jittered"
    },
    {
     "cost_ms": 34.626349,
     "error_db": 22.4695215121605,
     "knobs": {
      "jitter": 0.0,
      "sample_mm": 3.0
     },
     "label": "3.00 mm"
    },
    {
     "cost_ms": 34.930558,
     "error_db": 22.568098153984543,
     "knobs": {
      "jitter": 1.0,
      "sample_mm": 3.0
     },
     "label": "3.00 mm, jittered"
    },
    {
     "cost_ms": 29.950525,
     "error_db": 20.387659302177088,
     "knobs": {
      "jitter": 0.0,
      "sample_mm": 4.0
     },
     "label": "4.00 mm"
    },
    {
     "cost_ms": 27.352327,
     "error_db": 20.979511598752424,
     "knobs": {
      "jitter": 1.0,
      "sample_mm": 4.0
     },
     "label": "4.00 mm, jittered"
    },
    {
     "cost_ms": 715.65421,
     "error_db": null,
     "knobs": {
      "jitter": 0.0,
      "sample_mm": 0.1
     },
     "label": "0.10 mm (converged reference)"
    }
   ],
   "source": "shipped defaults: calibrated on llvmpipe (LLVM 15.0.6, 256 bits), 192\u00d7144, 2026-12-21, reference 0.10 mm"
  },
  {
   "component": "skull.iso",
   "converged_db": 60.0,
   "fixed_ms": 23.783774666666666,
   "pixels": 27648.0,
   "points": [
    {
     "cost_ms": 959.680376,
     "error_db": 68.06037761761634,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.25,
      "substep_vox": 0.5
     },
     "label": "0.25 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 864.897592,
     "error_db": 47.601350154904296,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.25,
      "substep_vox": 0.0
     },
     "label": "0.25 mm refined"
    },
    {
     "cost_ms": 508.614047,
     "error_db": 69.79816888566938,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.5,
      "substep_vox": 0.5
     },
     "label": "0.50 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 447.505578,
     "error_db": 39.828931855080285,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.5,
      "substep_vox": 0.0
     },
     "label": "0.50 mm refined"
    },
    {
     "cost_ms": 303.453011,
     "error_db": 70.02700546693606,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.5
     },
     "label": "1.00 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 235.833755,
     "error_db": 27.237567916385906,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.0
     },
     "label": "1.00 mm refined"
    },
    {
     "cost_ms": 222.82884,
     "error_db": 40.18858919164253,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.5,
      "substep_vox": 0.5
     },
     "label": "1.50 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 161.957734,
     "error_db": 22.106567247995585,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.5,
      "substep_vox": 0.0
     },
     "label": "1.50 mm refined"
    },
    {
     "cost_ms": 188.055722,
     "error_db": 39.72752988449396,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 2.0,
      "substep_vox": 0.5
     },
     "label": "2.00 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 130.437891,
     "error_db": 20.18435145097979,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 2.0,
      "substep_vox": 0.0
     },
     "label": "2.00 mm refined"
    },
    {
     "cost_ms": 154.401836,
     "error_db": 36.91914134813292,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 3.0,
      "substep_vox": 0.5
     },
     "label": "3.00 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 88.609558,
     "error_db": 18.284348060668055,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 3.0,
      "substep_vox": 0.0
     },
     "label": "3.00 mm refined"
    },
    {
     "cost_ms": 164.25556,
     "error_db": 36.622209154581505,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 4.0,
      "substep_vox": 0.5
     },
     "label": "4.00 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 71.614525,
     "error_db": 17.609191429485335,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 4.0,
      "substep_vox": 0.0
     },
     "label": "4.00 mm refined"
    },
    {
     "cost_ms": 1182.684298,
     "error_db": null,
     "knobs": {
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.2,
      "substep_vox": 0.5
     },
     "label": "0.20 mm (converged reference)"
    }
   ],
   "source": "shipped defaults: calibrated on llvmpipe (LLVM 15.0.6, 256 bits), 192\u00d7144, 2026-12-21, reference 0.20 mm"
  }
 ],
 "version": 1
})json"
