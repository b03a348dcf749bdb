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
   "fixed_ms": 12.894052333333333,
   "pixels": 27648.0,
   "points": [
    {
     "cost_ms": 396.898158,
     "error_db": 46.8270936021706,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 0.25
     },
     "label": "0.25 mm"
    },
    {
     "cost_ms": 191.644115,
     "error_db": 28.283265209045126,
     "error_db_4x": 32.00645348801081,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 1.0,
      "sample_mm": 0.25
     },
     "label": "0.25 mm, 1/1.5 resolution"
    },
    {
     "cost_ms": 202.891924,
     "error_db": 42.17009569675965,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 0.5
     },
     "label": "0.50 mm"
    },
    {
     "cost_ms": 105.636072,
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
     "cost_ms": 116.101831,
     "error_db": 35.77507105884551,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 1.0
     },
     "label": "1.00 mm"
    },
    {
     "cost_ms": 58.382067,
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
     "cost_ms": 84.234587,
     "error_db": 32.246166874047695,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 1.5
     },
     "label": "1.50 mm"
    },
    {
     "cost_ms": 42.142632,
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
     "cost_ms": 63.654365,
     "error_db": 27.571070914889443,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 2.0
     },
     "label": "2.00 mm"
    },
    {
     "cost_ms": 33.928429,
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
     "cost_ms": 46.250354,
     "error_db": 22.568098153984543,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 3.0
     },
     "label": "3.00 mm"
    },
    {
     "cost_ms": 26.21451,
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
     "cost_ms": 35.651881,
     "error_db": 20.979511598752424,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 4.0
     },
     "label": "4.00 mm"
    },
    {
     "cost_ms": 18.539214,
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
     "cost_ms": 965.616581,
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
   "fixed_ms": 20.978576999999987,
   "pixels": 27648.0,
   "points": [
    {
     "cost_ms": 1223.017404,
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
     "cost_ms": 626.963707,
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
     "cost_ms": 1113.895043,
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
     "cost_ms": 641.144773,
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
     "cost_ms": 328.883619,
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
     "cost_ms": 569.795152,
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
     "cost_ms": 375.320417,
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
     "cost_ms": 189.862181,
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
     "cost_ms": 280.554516,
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
     "cost_ms": 275.57812,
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
     "cost_ms": 133.281796,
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
     "cost_ms": 200.168989,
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
     "cost_ms": 195.643992,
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
     "cost_ms": 109.901183,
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
     "cost_ms": 157.905667,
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
     "cost_ms": 157.381109,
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
     "cost_ms": 88.776846,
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
     "cost_ms": 106.390298,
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
     "cost_ms": 174.229703,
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
     "cost_ms": 84.253623,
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
     "cost_ms": 88.637181,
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
     "cost_ms": 1535.412845,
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
