// The shipped trade tables (trephine calibrate on the development machine, 2026-12-22).
R"json({
 "format": "trephine-quality-tables",
 "machine": {
  "build": "measured on the development machine (Debian 12, 2 cores, Mesa llvmpipe)",
  "renderer": "shipped defaults"
 },
 "tables": [
  {
   "component": "skull.fvr",
   "converged_db": 60.0,
   "fixed_ms": 6.462035333333334,
   "pixels": 27648.0,
   "points": [
    {
     "cost_ms": 147.932316,
     "error_db": 42.17009569675965,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 0.5
     },
     "label": "0.50 mm"
    },
    {
     "cost_ms": 115.316901,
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
     "cost_ms": 73.742692,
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
     "cost_ms": 101.880288,
     "error_db": 39.41206572363994,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 0.75
     },
     "label": "0.75 mm"
    },
    {
     "cost_ms": 81.81063,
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
     "cost_ms": 52.096772,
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
     "cost_ms": 77.58487,
     "error_db": 35.77507105884551,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 1.0
     },
     "label": "1.00 mm"
    },
    {
     "cost_ms": 56.870264,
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
     "cost_ms": 37.767678,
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
     "cost_ms": 49.792022,
     "error_db": 32.246166874047695,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 1.5
     },
     "label": "1.50 mm"
    },
    {
     "cost_ms": 40.698151,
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
     "cost_ms": 31.723876,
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
     "cost_ms": 36.741624,
     "error_db": 27.571070914889443,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 2.0
     },
     "label": "2.00 mm"
    },
    {
     "cost_ms": 31.469221,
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
     "cost_ms": 20.544032,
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
     "cost_ms": 27.287516,
     "error_db": 22.568098153984543,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 3.0
     },
     "label": "3.00 mm"
    },
    {
     "cost_ms": 21.189671,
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
     "cost_ms": 14.085439,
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
     "cost_ms": 21.11068,
     "error_db": 20.979511598752424,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 1.0,
      "sample_mm": 4.0
     },
     "label": "4.00 mm"
    },
    {
     "cost_ms": 16.828705,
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
     "cost_ms": 15.537825,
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
     "cost_ms": 671.584649,
     "error_db": null,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "sample_mm": 0.1
     },
     "label": "0.10 mm (converged reference)"
    }
   ],
   "source": "shipped defaults: calibrated on llvmpipe (LLVM 15.0.6, 256 bits), 192\u00d7144, 2026-12-22, reference 0.10 mm"
  },
  {
   "component": "skull.iso",
   "converged_db": 60.0,
   "fixed_ms": 22.058705666666665,
   "pixels": 27648.0,
   "points": [
    {
     "cost_ms": 388.417793,
     "error_db": 77.40639260693877,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.5,
      "whole_ray": 0.0
     },
     "label": "1.00 mm refined, exact crossings per step"
    },
    {
     "cost_ms": 222.901134,
     "error_db": 45.404031433142016,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 2.0,
      "substep_vox": 0.5,
      "whole_ray": 0.0
     },
     "label": "2.00 mm refined, exact crossings per step"
    },
    {
     "cost_ms": 181.745351,
     "error_db": 20.160475763634903,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 2.0,
      "substep_vox": 0.0,
      "whole_ray": 0.0
     },
     "label": "2.00 mm refined"
    },
    {
     "cost_ms": 174.101691,
     "error_db": 40.99163126643649,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 4.0,
      "substep_vox": 0.5,
      "whole_ray": 0.0
     },
     "label": "4.00 mm refined, exact crossings per step"
    },
    {
     "cost_ms": 96.993038,
     "error_db": 17.59608742344651,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 4.0,
      "substep_vox": 0.0,
      "whole_ray": 0.0
     },
     "label": "4.00 mm refined"
    },
    {
     "cost_ms": 42.462821,
     "error_db": 26.462897589524243,
     "error_db_4x": 28.99815757283494,
     "knobs": {
      "image_sample": 1.25,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.5,
      "whole_ray": 1.0
     },
     "label": "exact, whole ray, 1/1.25 resolution"
    },
    {
     "cost_ms": 30.7807,
     "error_db": 25.83870131445591,
     "error_db_4x": 28.356664649377457,
     "knobs": {
      "image_sample": 1.5,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.5,
      "whole_ray": 1.0
     },
     "label": "exact, whole ray, 1/1.5 resolution"
    },
    {
     "cost_ms": 34.92294,
     "error_db": 24.023773528107462,
     "error_db_4x": 26.72705778572776,
     "knobs": {
      "image_sample": 2.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.5,
      "whole_ray": 1.0
     },
     "label": "exact, whole ray, 1/2 resolution"
    },
    {
     "cost_ms": 24.843381,
     "error_db": 23.811924408397505,
     "error_db_4x": 25.913054136547117,
     "knobs": {
      "image_sample": 3.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.5,
      "whole_ray": 1.0
     },
     "label": "exact, whole ray, 1/3 resolution"
    },
    {
     "cost_ms": 67.052339,
     "error_db": null,
     "knobs": {
      "image_sample": 1.0,
      "jitter": 0.0,
      "refine": 1.0,
      "sample_mm": 1.0,
      "substep_vox": 0.5,
      "whole_ray": 1.0
     },
     "label": "exact, whole ray (converged reference)"
    }
   ],
   "source": "shipped defaults: calibrated on llvmpipe (LLVM 15.0.6, 256 bits), 192\u00d7144, 2026-12-22, reference the exact whole ray"
  }
 ],
 "version": 1
})json"
