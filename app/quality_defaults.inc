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
   "fixed_ms": 13.936960000000001,
   "pixels": 27648.0,
   "points": [
    {
     "cost_ms": 313.545792,
     "error_db": 46.8270936021706,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 0.25
     },
     "label": "0.25 mm"
    },
    {
     "cost_ms": 320.78684,
     "error_db": 28.283265209045126,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 0.25
     },
     "label": "0.25 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 154.995616,
     "error_db": 26.026878465541586,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 1.0,
      "sample_mm": 0.25
     },
     "label": "0.25 mm, 1/2 resolution"
    },
    {
     "cost_ms": 163.999482,
     "error_db": 42.17009569675965,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 0.5
     },
     "label": "0.50 mm"
    },
    {
     "cost_ms": 87.779337,
     "error_db": 28.2546057597672,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 0.5
     },
     "label": "0.50 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 86.900604,
     "error_db": 25.98403298555435,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 1.0,
      "sample_mm": 0.5
     },
     "label": "0.50 mm, 1/2 resolution"
    },
    {
     "cost_ms": 88.366896,
     "error_db": 35.77507105884551,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 1.0
     },
     "label": "1.00 mm"
    },
    {
     "cost_ms": 49.529679,
     "error_db": 27.98991657029003,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 1.0
     },
     "label": "1.00 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 47.935072,
     "error_db": 25.87317249495603,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 1.0,
      "sample_mm": 1.0
     },
     "label": "1.00 mm, 1/2 resolution"
    },
    {
     "cost_ms": 63.398269,
     "error_db": 32.246166874047695,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 1.5
     },
     "label": "1.50 mm"
    },
    {
     "cost_ms": 39.698729,
     "error_db": 27.61578865698716,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 1.5
     },
     "label": "1.50 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 36.33392,
     "error_db": 25.547919748648738,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 1.0,
      "sample_mm": 1.5
     },
     "label": "1.50 mm, 1/2 resolution"
    },
    {
     "cost_ms": 48.156724,
     "error_db": 27.571070914889443,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 2.0
     },
     "label": "2.00 mm"
    },
    {
     "cost_ms": 28.07352,
     "error_db": 26.40413011975159,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 2.0
     },
     "label": "2.00 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 29.830916,
     "error_db": 24.766780337411312,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 1.0,
      "sample_mm": 2.0
     },
     "label": "2.00 mm, 1/2 resolution"
    },
    {
     "cost_ms": 34.984821,
     "error_db": 22.568098153984543,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 3.0
     },
     "label": "3.00 mm"
    },
    {
     "cost_ms": 21.234096,
     "error_db": 23.613523948217118,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 3.0
     },
     "label": "3.00 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 20.993878,
     "error_db": 22.886503822060014,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 1.0,
      "sample_mm": 3.0
     },
     "label": "3.00 mm, 1/2 resolution"
    },
    {
     "cost_ms": 30.204308,
     "error_db": 20.979511598752424,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 4.0
     },
     "label": "4.00 mm"
    },
    {
     "cost_ms": 17.125101,
     "error_db": 22.21930764483752,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 4.0
     },
     "label": "4.00 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 17.889968,
     "error_db": 21.63901952788555,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 1.0,
      "sample_mm": 4.0
     },
     "label": "4.00 mm, 1/2 resolution"
    },
    {
     "cost_ms": 728.815132,
     "error_db": null,
     "knobs": {
      "image_sample": 1.0,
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
   "fixed_ms": 30.134982666666666,
   "pixels": 27648.0,
   "points": [
    {
     "cost_ms": 962.222898,
     "error_db": 68.06037761761634,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.25,
      "substep_vox": 0.5
     },
     "label": "0.25 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 578.245926,
     "error_db": 25.862148838618573,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.25,
      "substep_vox": 0.5
     },
     "label": "0.25 mm refined, sub-steps 0.5 vox, 1/1.5 resolution"
    },
    {
     "cost_ms": 589.665211,
     "error_db": 24.03601662228049,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.25,
      "substep_vox": 0.5
     },
     "label": "0.25 mm refined, sub-steps 0.5 vox, 1/2 resolution"
    },
    {
     "cost_ms": 901.142252,
     "error_db": 47.601350154904296,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.25,
      "substep_vox": 0.0
     },
     "label": "0.25 mm refined"
    },
    {
     "cost_ms": 522.343191,
     "error_db": 69.79816888566938,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.5,
      "substep_vox": 0.5
     },
     "label": "0.50 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 319.229725,
     "error_db": 25.862817507822097,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.5,
      "substep_vox": 0.5
     },
     "label": "0.50 mm refined, sub-steps 0.5 vox, 1/1.5 resolution"
    },
    {
     "cost_ms": 316.126415,
     "error_db": 24.034762111964532,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.5,
      "substep_vox": 0.5
     },
     "label": "0.50 mm refined, sub-steps 0.5 vox, 1/2 resolution"
    },
    {
     "cost_ms": 451.869629,
     "error_db": 39.828931855080285,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 0.5,
      "substep_vox": 0.0
     },
     "label": "0.50 mm refined"
    },
    {
     "cost_ms": 299.611306,
     "error_db": 70.02700546693606,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.5
     },
     "label": "1.00 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 180.822048,
     "error_db": 25.862736131520478,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.5
     },
     "label": "1.00 mm refined, sub-steps 0.5 vox, 1/1.5 resolution"
    },
    {
     "cost_ms": 184.934037,
     "error_db": 24.043004011248108,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.5
     },
     "label": "1.00 mm refined, sub-steps 0.5 vox, 1/2 resolution"
    },
    {
     "cost_ms": 238.261188,
     "error_db": 27.237567916385906,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.0
     },
     "label": "1.00 mm refined"
    },
    {
     "cost_ms": 228.433623,
     "error_db": 40.18858919164253,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.5,
      "substep_vox": 0.5
     },
     "label": "1.50 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 130.324275,
     "error_db": 25.864460268533453,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.5,
      "substep_vox": 0.5
     },
     "label": "1.50 mm refined, sub-steps 0.5 vox, 1/1.5 resolution"
    },
    {
     "cost_ms": 136.939112,
     "error_db": 24.042749081090303,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.5,
      "substep_vox": 0.5
     },
     "label": "1.50 mm refined, sub-steps 0.5 vox, 1/2 resolution"
    },
    {
     "cost_ms": 163.27891,
     "error_db": 22.106567247995585,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.5,
      "substep_vox": 0.0
     },
     "label": "1.50 mm refined"
    },
    {
     "cost_ms": 196.331531,
     "error_db": 39.72752988449396,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 2.0,
      "substep_vox": 0.5
     },
     "label": "2.00 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 111.720318,
     "error_db": 25.813199873137755,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 2.0,
      "substep_vox": 0.5
     },
     "label": "2.00 mm refined, sub-steps 0.5 vox, 1/1.5 resolution"
    },
    {
     "cost_ms": 117.273663,
     "error_db": 24.040872904178777,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 2.0,
      "substep_vox": 0.5
     },
     "label": "2.00 mm refined, sub-steps 0.5 vox, 1/2 resolution"
    },
    {
     "cost_ms": 128.9304,
     "error_db": 20.18435145097979,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 2.0,
      "substep_vox": 0.0
     },
     "label": "2.00 mm refined"
    },
    {
     "cost_ms": 150.337927,
     "error_db": 36.91914134813292,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 3.0,
      "substep_vox": 0.5
     },
     "label": "3.00 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 85.231204,
     "error_db": 25.783392138331426,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 3.0,
      "substep_vox": 0.5
     },
     "label": "3.00 mm refined, sub-steps 0.5 vox, 1/1.5 resolution"
    },
    {
     "cost_ms": 92.552337,
     "error_db": 23.9857078708323,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 3.0,
      "substep_vox": 0.5
     },
     "label": "3.00 mm refined, sub-steps 0.5 vox, 1/2 resolution"
    },
    {
     "cost_ms": 89.591247,
     "error_db": 18.284348060668055,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 3.0,
      "substep_vox": 0.0
     },
     "label": "3.00 mm refined"
    },
    {
     "cost_ms": 163.244785,
     "error_db": 36.622209154581505,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 4.0,
      "substep_vox": 0.5
     },
     "label": "4.00 mm refined, sub-steps 0.5 vox"
    },
    {
     "cost_ms": 90.974702,
     "error_db": 25.845475689806182,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 4.0,
      "substep_vox": 0.5
     },
     "label": "4.00 mm refined, sub-steps 0.5 vox, 1/1.5 resolution"
    },
    {
     "cost_ms": 94.589545,
     "error_db": 24.040735495406555,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 4.0,
      "substep_vox": 0.5
     },
     "label": "4.00 mm refined, sub-steps 0.5 vox, 1/2 resolution"
    },
    {
     "cost_ms": 75.836695,
     "error_db": 17.609191429485335,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 4.0,
      "substep_vox": 0.0
     },
     "label": "4.00 mm refined"
    },
    {
     "cost_ms": 1186.634943,
     "error_db": null,
     "knobs": {
      "image_sample": 1.0,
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
