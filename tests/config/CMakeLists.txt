# The configuration across the services: one file, each service's typed config read from it as its
# main() reads it (config::load_service_config).
cdcr_add_tests(cdcr_config_system_tests
               LIBS cdcr::plant_service cdcr::motor_bridge cdcr::estimator_service cdcr::controller_service cdcr::study
               SOURCES shared_constants_test.cpp)
target_compile_definitions(cdcr_config_system_tests PRIVATE CDCR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
