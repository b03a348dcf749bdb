// SPDX-License-Identifier: GPL-2.0-or-later
// All ITK registration code of Trephine lives in this one translation unit.
#include "planning/brain/registration.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include <itkAffineTransform.h>
#include <itkCenteredTransformInitializer.h>
#include <itkCommand.h>
#include <itkDiscreteGaussianImageFilter.h>
#include <itkEuler3DTransform.h>
#include <itkImage.h>
#include <itkImageMaskSpatialObject.h>
#include <itkImageRegistrationMethodv4.h>
#include <itkMattesMutualInformationImageToImageMetricv4.h>
#include <itkMeanSquaresImageToImageMetricv4.h>
#include <itkRegistrationParameterScalesFromPhysicalShift.h>
#include <itkRegularStepGradientDescentOptimizerv4.h>
#include <itkSimilarity3DTransform.h>
#include <itkHDF5TransformIOFactory.h>
#include <itkMultiThreaderBase.h>
#include <itkTransformFactory.h>
#include <itkTxtTransformIOFactory.h>
#include <itkTransformFileReader.h>
#include <itkTransformFileWriter.h>

#include "planning/case/itk_convert.h"
#include "simulation/common/atomic_file.h"

namespace trephine::brain {

namespace {

using FloatImage = itk::Image<float, 3>;
using MaskImage = itk::Image<unsigned char, 3>;
using Affine = itk::AffineTransform<double, 3>;
using Rigid = itk::Euler3DTransform<double>;

FloatImage::Pointer smooth(FloatImage::Pointer in, double sigmaMm) {
    auto f = itk::DiscreteGaussianImageFilter<FloatImage, FloatImage>::New();
    f->SetInput(in);
    f->SetVariance(sigmaMm * sigmaMm);
    f->SetUseImageSpacingOn();
    f->Update();
    return f->GetOutput();
}

glm::dmat4 toGlm(const itk::MatrixOffsetTransformBase<double, 3, 3>* t) {
    glm::dmat4 m(1.0);
    const auto& M = t->GetMatrix();
    const auto& off = t->GetOffset();
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m[c][r] = M[unsigned(r)][unsigned(c)];
        m[3][r] = off[unsigned(r)];
    }
    return m;
}

class ProgressObserver : public itk::Command {
  public:
    using Self = ProgressObserver;
    using Superclass = itk::Command;
    using Pointer = itk::SmartPointer<Self>;
    itkNewMacro(Self);
    std::function<void(double, const std::string&)> fn;
    std::string stage;
    double base = 0, span = 1;
    int maxIter = 1;
    void Execute(itk::Object* caller, const itk::EventObject& e) override { Execute(static_cast<const itk::Object*>(caller), e); }
    void Execute(const itk::Object* caller, const itk::EventObject& e) override {
        if (!itk::IterationEvent().CheckEvent(&e) || !fn) return;
        const auto* opt = dynamic_cast<const itk::RegularStepGradientDescentOptimizerv4<double>*>(caller);
        if (!opt) return;
        std::ostringstream s;
        s << stage << ": iteration " << opt->GetCurrentIteration() << ", metric " << opt->GetValue();
        fn(base + span * std::min(1.0, double(opt->GetCurrentIteration()) / maxIter), s.str());
    }
};

template <class Metric, class Transform>
typename Transform::Pointer runRegistration(FloatImage::Pointer fixed, FloatImage::Pointer moving, typename Transform::Pointer init,
                                            typename Metric::Pointer metric, const std::vector<unsigned>& shrink,
                                            const std::vector<double>& sigmas, int iterations, double learningRate,
                                            MaskImage::Pointer fixedMask, ProgressObserver* obs) {
    using Optimizer = itk::RegularStepGradientDescentOptimizerv4<double>;
    using Method = itk::ImageRegistrationMethodv4<FloatImage, FloatImage, Transform>;
    auto optimizer = Optimizer::New();
    optimizer->SetLearningRate(learningRate);
    optimizer->SetMinimumStepLength(1e-5);
    optimizer->SetRelaxationFactor(0.7);
    optimizer->SetNumberOfIterations(itk::SizeValueType(iterations));
    optimizer->SetGradientMagnitudeTolerance(1e-6);
    auto scales = itk::RegistrationParameterScalesFromPhysicalShift<Metric>::New();
    scales->SetMetric(metric);
    optimizer->SetScalesEstimator(scales);
    optimizer->SetDoEstimateLearningRateOnce(true);
    if (obs) optimizer->AddObserver(itk::IterationEvent(), obs);
    if (fixedMask) {
        auto so = itk::ImageMaskSpatialObject<3>::New();
        so->SetImage(fixedMask);
        so->Update();
        metric->SetFixedImageMask(so);
    }
    auto method = Method::New();
    method->SetFixedImage(fixed);
    method->SetMovingImage(moving);
    method->SetMetric(metric);
    method->SetOptimizer(optimizer);
    method->SetInitialTransform(init);
    method->InPlaceOn();
    typename Method::ShrinkFactorsArrayType sf(shrink.size());
    typename Method::SmoothingSigmasArrayType ss(sigmas.size());
    for (std::size_t i = 0; i < shrink.size(); ++i) sf[i] = shrink[i], ss[i] = sigmas[i];
    method->SetNumberOfLevels(itk::SizeValueType(shrink.size()));
    method->SetShrinkFactorsPerLevel(sf);
    method->SetSmoothingSigmasPerLevel(ss);
    method->SetSmoothingSigmasAreSpecifiedInPhysicalUnits(true);
    method->SetMetricSamplingStrategy(Method::MetricSamplingStrategyEnum::RANDOM);
    method->SetMetricSamplingPercentage(0.25);
    method->MetricSamplingReinitializeSeed(121212);
    method->Update();
    return init;
}

} // namespace

Image brainMaskInCt(const Image& brainMask, const ImageGeometry& ctGrid, const glm::dmat4& ctToMri) {
    return resampleMask(brainMask, ctGrid, [&](const glm::dvec3& p) { return glm::dvec3(ctToMri * glm::dvec4(p, 1.0)); });
}

RegistrationResult registerMriToCt(const Image& ct, const Image& cavity, const Image& mri, const Image& brainMask,
                                   const RegistrationOptions& opt,
                                   const std::function<void(double, const std::string&)>& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    // The registration's ITK objects run on one thread: threaded, ITK 5.2's Mattes metric adds
    // its threads' parts in arrival order, the transform differed in its 8th digit from run to
    // run, and the brain mask resampled through it gave TetGen another mesh (the default case
    // built twice on one machine: 47,895 and 49,627 brain tets, 2026-12-22). A case must not
    // depend on the scheduler or the core count; on the 2-core VM the case build took as long.
    struct OneItkThread {
        const int saved = int(itk::MultiThreaderBase::GetGlobalDefaultNumberOfThreads());
        OneItkThread() { itk::MultiThreaderBase::SetGlobalDefaultNumberOfThreads(1); }
        ~OneItkThread() { itk::MultiThreaderBase::SetGlobalDefaultNumberOfThreads(itk::ThreadIdType(saved)); }
    } oneThread;
    RegistrationResult res;
    std::ostringstream log;
    try {
        auto obs = ProgressObserver::New();
        obs->fn = progress;
        if (opt.samePatient) {
            auto fixed = toItkImage<FloatImage>(ct), moving = toItkImage<FloatImage>(mri);
            auto rigid = Rigid::New();
            auto init = itk::CenteredTransformInitializer<Rigid, FloatImage, FloatImage>::New();
            init->SetTransform(rigid);
            init->SetFixedImage(fixed);
            init->SetMovingImage(moving);
            init->GeometryOn();
            init->InitializeTransform();
            res.initial = overlap(brainMaskInCt(brainMask, ct.geometry(), toGlm(rigid)), cavity);
            auto metric = itk::MattesMutualInformationImageToImageMetricv4<FloatImage, FloatImage>::New();
            metric->SetNumberOfHistogramBins(32);
            obs->stage = "rigid + mutual information", obs->base = 0, obs->span = 1, obs->maxIter = opt.iterations * 3;
            runRegistration<itk::MattesMutualInformationImageToImageMetricv4<FloatImage, FloatImage>, Rigid>(
                fixed, moving, rigid, metric, {4, 2, 1}, {2.0, 1.0, 0.0}, opt.iterations, 1.0, nullptr, obs.GetPointer());
            res.ctToMri = toGlm(rigid);
            res.affine = res.final = overlap(brainMaskInCt(brainMask, ct.geometry(), res.ctToMri), cavity);
            log << "rigid + Mattes MI: Dice " << res.final.dice << "\n";
        } else {
            // Stage 1: masks, smoothed so the metric has a gradient.
            auto fixed = smooth(toItkImage<FloatImage>(cavity), 2.0), moving = smooth(toItkImage<FloatImage>(brainMask), 2.0);
            // A similarity (rigid + scale) stage first: rotation is well conditioned there and
            // poorly in the 12 parameters of a free affine. Moments give centre and shift; the
            // volume ratio the starting scale.
            using Similarity = itk::Similarity3DTransform<double>;
            auto sim = Similarity::New();
            auto init = itk::CenteredTransformInitializer<Similarity, FloatImage, FloatImage>::New();
            init->SetTransform(sim);
            init->SetFixedImage(fixed);
            init->SetMovingImage(moving);
            init->MomentsOn();
            init->InitializeTransform();
            const double s = std::cbrt(volumeMm3(brainMask) / volumeMm3(cavity)); // CT → MRI scale
            sim->SetScale(s);
            using MS = itk::MeanSquaresImageToImageMetricv4<FloatImage, FloatImage>;
            obs->stage = "similarity, brain mask to cavity", obs->base = 0.0, obs->span = 0.3, obs->maxIter = opt.iterations;
            runRegistration<MS, Similarity>(fixed, moving, sim, MS::New(), {4, 2}, {2.0, 1.0}, opt.iterations, 1.0, nullptr,
                                            obs.GetPointer());
            res.initial = overlap(brainMaskInCt(brainMask, ct.geometry(), toGlm(sim)), cavity);
            log << "similarity (initial scale " << s << ", final " << sim->GetScale() << "): inside " << res.initial.inside
                << ", Dice " << res.initial.dice << "\n";
            auto affine = Affine::New();
            affine->SetCenter(sim->GetCenter());
            affine->SetMatrix(sim->GetMatrix());
            affine->SetTranslation(sim->GetTranslation());
            obs->stage = "affine, brain mask to cavity", obs->base = 0.3, obs->span = 0.3, obs->maxIter = opt.iterations;
            runRegistration<MS, Affine>(fixed, moving, affine, MS::New(), {4, 2, 1}, {2.0, 1.0, 0.0}, opt.iterations, 1.0,
                                        nullptr, obs.GetPointer());
            res.ctToMri = toGlm(affine);
            res.affine = res.final = overlap(brainMaskInCt(brainMask, ct.geometry(), res.ctToMri), cavity);
            log << "affine on masks: inside " << res.affine.inside << ", Dice " << res.affine.dice << "\n";
            if (opt.refineWithMutualInformation) {
                // Stage 2: the images, inside the (dilated) cavity.
                auto ctImg = toItkImage<FloatImage>(ct), mriImg = toItkImage<FloatImage>(mri);
                auto fixedMask = toItkImage<MaskImage>(dilate(cavity, 5.0));
                auto refined = Affine::New();
                refined->SetFixedParameters(affine->GetFixedParameters());
                refined->SetParameters(affine->GetParameters());
                using MI = itk::MattesMutualInformationImageToImageMetricv4<FloatImage, FloatImage>;
                auto mi = MI::New();
                mi->SetNumberOfHistogramBins(32);
                obs->stage = "affine, mutual information", obs->base = 0.6, obs->span = 0.4, obs->maxIter = opt.iterations / 2;
                runRegistration<MI, Affine>(ctImg, mriImg, refined, mi, {2, 1}, {1.0, 0.0}, opt.iterations / 2, 0.25,
                                            fixedMask, obs.GetPointer());
                const glm::dmat4 m = toGlm(refined);
                const Overlap o = overlap(brainMaskInCt(brainMask, ct.geometry(), m), cavity);
                log << "Mattes MI refinement: inside " << o.inside << ", Dice " << o.dice;
                // Kept when the two fit figures together improve (the brain inside the cavity
                // matters for the simulation as much as the overall overlap).
                if (o.dice + o.inside > res.affine.dice + res.affine.inside) {
                    res.ctToMri = m;
                    res.final = o;
                    res.miKept = true;
                    log << " (kept)\n";
                } else {
                    log << " (the fit figures together are worse than after the mask stage: not kept)\n";
                }
            }
        }
    } catch (const itk::ExceptionObject& e) {
        throw Error(std::string("registration failed: ") + e.GetDescription());
    }
    res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    res.log = log.str();
    if (progress) progress(1.0, "registration done");
    return res;
}

namespace {
void registerTransformIo() {
    static const bool once = [] {
        itk::TxtTransformIOFactory::RegisterOneFactory();
        itk::HDF5TransformIOFactory::RegisterOneFactory();
        itk::TransformFactory<Affine>::RegisterTransform();
        return true;
    }();
    (void)once;
}
} // namespace

void writeTransform(const glm::dmat4& m, const std::string& path) {
    registerTransformIo();
    auto t = Affine::New();
    Affine::MatrixType M;
    Affine::OutputVectorType off;
    for (unsigned r = 0; r < 3; ++r) {
        for (unsigned c = 0; c < 3; ++c) M[r][c] = m[int(c)][int(r)];
        off[r] = m[3][int(r)];
    }
    t->SetMatrix(M);
    t->SetOffset(off);
    writeAtomically(path, [&](const std::string& tmp) {
        auto w = itk::TransformFileWriterTemplate<double>::New();
        w->SetInput(t);
        w->SetFileName(tmp);
        try {
            w->Update();
        } catch (const itk::ExceptionObject& e) {
            throw Error(path + ": cannot write the transform: " + e.GetDescription());
        }
    });
}

glm::dmat4 readTransform(const std::string& path) {
    registerTransformIo();
    auto r = itk::TransformFileReaderTemplate<double>::New();
    r->SetFileName(path);
    try {
        r->Update();
    } catch (const itk::ExceptionObject& e) {
        throw Error(path + ": cannot read the transform: " + e.GetDescription());
    }
    const auto* list = r->GetTransformList();
    if (list->empty()) throw Error(path + ": holds no transform");
    const auto* t = dynamic_cast<const itk::MatrixOffsetTransformBase<double, 3, 3>*>(list->front().GetPointer());
    if (!t) throw Error(path + ": the transform is not affine");
    return toGlm(t);
}

} // namespace trephine::brain
