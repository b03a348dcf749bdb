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
   "fixed_ms": 10.203217999999998,
   "pixels": 27648.0,
   "points": [
    {
     "cost_ms": 229.698502,
     "error_db": 42.17009569675965,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 0.5
     },
     "label": "0.50 mm"
    },
    {
     "cost_ms": 145.250619,
     "error_db": 28.8267922656615,
     "error_db_4x": 32.69097334979665,
     "knobs": {
      "image_sample": 1.25,
      "jitter": 1.0,
      "sample_mm": 0.5
     },
     "label": "0.50 mm, 1/1.25 resolution"
    },
    {
     "cost_ms": 105.8928,
     "error_db": 28.2546057597672,
     "error_db_4x": 31.927043639095835,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 0.5
     },
     "label": "0.50 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 171.762394,
     "error_db": 39.41206572363994,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 0.75
     },
     "label": "0.75 mm"
    },
    {
     "cost_ms": 100.182356,
     "error_db": 28.728044140743762,
     "error_db_4x": 32.43722103071176,
     "knobs": {
      "image_sample": 1.25,
      "jitter": 1.0,
      "sample_mm": 0.75
     },
     "label": "0.75 mm, 1/1.25 resolution"
    },
    {
     "cost_ms": 78.544792,
     "error_db": 28.15132633937074,
     "error_db_4x": 31.72079564920576,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 0.75
     },
     "label": "0.75 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 126.399241,
     "error_db": 35.77507105884551,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 1.0
     },
     "label": "1.00 mm"
    },
    {
     "cost_ms": 72.013083,
     "error_db": 28.554597271291414,
     "error_db_4x": 32.013757249017104,
     "knobs": {
      "image_sample": 1.25,
      "jitter": 1.0,
      "sample_mm": 1.0
     },
     "label": "1.00 mm, 1/1.25 resolution"
    },
    {
     "cost_ms": 65.370894,
     "error_db": 27.98991657029003,
     "error_db_4x": 31.32662418394133,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 1.0
     },
     "label": "1.00 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 96.93957,
     "error_db": 32.246166874047695,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 1.5
     },
     "label": "1.50 mm"
    },
    {
     "cost_ms": 54.36682,
     "error_db": 27.99721172026176,
     "error_db_4x": 30.879883936978803,
     "knobs": {
      "image_sample": 1.25,
      "jitter": 1.0,
      "sample_mm": 1.5
     },
     "label": "1.50 mm, 1/1.25 resolution"
    },
    {
     "cost_ms": 43.079636,
     "error_db": 27.61578865698716,
     "error_db_4x": 30.364673528289778,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 1.5
     },
     "label": "1.50 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 76.676674,
     "error_db": 27.571070914889443,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 2.0
     },
     "label": "2.00 mm"
    },
    {
     "cost_ms": 43.199254,
     "error_db": 26.708158976300027,
     "error_db_4x": 28.454625788554434,
     "knobs": {
      "image_sample": 1.25,
      "jitter": 1.0,
      "sample_mm": 2.0
     },
     "label": "2.00 mm, 1/1.25 resolution"
    },
    {
     "cost_ms": 33.169324,
     "error_db": 26.40413011975159,
     "error_db_4x": 28.529891553033963,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 2.0
     },
     "label": "2.00 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 48.640024,
     "error_db": 22.568098153984543,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 3.0
     },
     "label": "3.00 mm"
    },
    {
     "cost_ms": 31.215514,
     "error_db": 23.775866717938243,
     "error_db_4x": 24.59080964607114,
     "knobs": {
      "image_sample": 1.25,
      "jitter": 1.0,
      "sample_mm": 3.0
     },
     "label": "3.00 mm, 1/1.25 resolution"
    },
    {
     "cost_ms": 24.50802,
     "error_db": 23.613523948217118,
     "error_db_4x": 24.455848712820224,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 3.0
     },
     "label": "3.00 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 41.765794,
     "error_db": 20.979511598752424,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 4.0
     },
     "label": "4.00 mm"
    },
    {
     "cost_ms": 25.557168,
     "error_db": 21.96785010216031,
     "error_db_4x": 22.76175133976009,
     "knobs": {
      "image_sample": 1.25,
      "jitter": 1.0,
      "sample_mm": 4.0
     },
     "label": "4.00 mm, 1/1.25 resolution"
    },
    {
     "cost_ms": 19.871461,
     "error_db": 22.21930764483752,
     "error_db_4x": 22.8278945161098,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 4.0
     },
     "label": "4.00 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 1011.474888,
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
   "fixed_ms": 31.51046800000001,
   "pixels": 27648.0,
   "points": [
    {
     "cost_ms": 1192.146297,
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
     "cost_ms": 614.923089,
     "error_db": 25.862148838618573,
     "error_db_4x": 28.35588000150567,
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
     "cost_ms": 583.02718,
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
     "cost_ms": 300.449972,
     "error_db": 25.862817507822097,
     "error_db_4x": 28.37277509237992,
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
     "cost_ms": 368.311159,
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
     "cost_ms": 179.713486,
     "error_db": 25.862736131520478,
     "error_db_4x": 28.3304380639698,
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
     "cost_ms": 229.596047,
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
     "cost_ms": 113.813844,
     "error_db": 25.864460268533453,
     "error_db_4x": 28.269520915053082,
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
     "cost_ms": 192.55486,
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
     "cost_ms": 197.451143,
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
     "cost_ms": 94.299883,
     "error_db": 25.813199873137755,
     "error_db_4x": 28.263258463537653,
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
     "cost_ms": 131.243706,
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
     "cost_ms": 159.810925,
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
     "cost_ms": 78.555963,
     "error_db": 25.783392138331426,
     "error_db_4x": 28.11851602370521,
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
     "cost_ms": 93.786016,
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
     "cost_ms": 169.503363,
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
     "cost_ms": 71.547567,
     "error_db": 25.845475689806182,
     "error_db_4x": 28.21299370444937,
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
     "cost_ms": 69.252557,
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
     "cost_ms": 1489.341361,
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
