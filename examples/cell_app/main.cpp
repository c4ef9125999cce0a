// cell_app TEMPLATES_DIR SCENE.pcd [CONFIG.yaml]
// Loads a template database and a camera scene, plans one grasp for the FANUC LR Mate 200iD/7L
// and prints the plan. Exit status 0 when an executable grasp was found.
#include <graspxfer/core/io.hpp>
#include <graspxfer/planner/planner.hpp>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s TEMPLATES_DIR SCENE.pcd [CONFIG.yaml]\n", argv[0]);
    return 2;
  }
  try {
    const auto database = graspxfer::TemplateDatabase::load(argv[1]);
    const graspxfer::Cloud scene = graspxfer::io::read_cloud(argv[2]);
    const graspxfer::PlannerConfig config =
        argc > 3 ? graspxfer::PlannerConfig::load(argv[3]) : graspxfer::PlannerConfig();
    const graspxfer::Planner planner(database, graspxfer::Robot::fanuc_lr_mate_200id_7l(), config);
    const graspxfer::ScenePlan plan = planner.plan_scene(scene);
    std::printf("%zu templates, %ld scene points, %zu objects: %s\n", database.size(), static_cast<long>(scene.rows()),
                plan.segmentation.objects.size(), plan.message.c_str());
    if (!plan.ok()) return 1;
    const graspxfer::GraspPlan& best = plan.chosen();
    const Eigen::Vector3d p = best.T_base_grasp.translation();
    std::printf("category %s, grasp '%s', width %.3f m, at (%.3f, %.3f, %.3f) m in the base frame\njoints:",
                best.category.c_str(), best.grasp.name.c_str(), best.grasp.width, p.x(), p.y(), p.z());
    for (Eigen::Index i = 0; i < best.joints.size(); ++i) std::printf(" %.4f", best.joints[i]);
    std::printf("\n");
    for (const auto& [stage, seconds] : best.timings) std::printf("  %-12s %7.1f ms\n", stage.c_str(), 1e3 * seconds);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cell_app: %s\n", e.what());
    return 2;
  }
}
