// SPDX-License-Identifier: GPL-2.0-or-later
// Force-included into planning/case/itk_io.cpp in the clang (fuzzing) build only. Why: Debian's
// ITK 5.2 ships an itk_compiler_detection.h generated for GCC alone ("#error Unsupported
// compiler" under clang). Clang 14 implements every feature that header tests for, so for this
// one include it is presented as the GCC 12 the ITK libraries were built with; the compiler's
// own macros are restored right after.
#pragma once
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Wbuiltin-macro-redefined"
#pragma push_macro("__clang__")
#pragma push_macro("__GNUC__")
#pragma push_macro("__GNUC_MINOR__")
#undef __clang__
#undef __GNUC__
#undef __GNUC_MINOR__
#define __GNUC__ 12
#define __GNUC_MINOR__ 2
#include <itk_compiler_detection.h>
#pragma pop_macro("__GNUC_MINOR__")
#pragma pop_macro("__GNUC__")
#pragma pop_macro("__clang__")
#pragma clang diagnostic pop
