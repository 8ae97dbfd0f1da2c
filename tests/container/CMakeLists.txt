# The containerised test (label container): docker/test.sh with the programs of this build tree
# (--prebuilt: CI has compiled them already, and the run image copies what cmake --install puts
# out) in the slim run image, the compose scene of a coordinator, two actors and a viewer driven
# through REST and WebSockets (docker/check_scene.py). It starts a Docker daemon of its own where
# none answers and leaves nothing behind; skipped (77) where this user cannot run one.
if(TARGET membrane-coordinator AND MEMBRANE_WITH_RENDER AND NOT MEMBRANE_SANITIZE AND NOT MEMBRANE_SANITIZE_THREADS)
  add_test(NAME container.compose_scene
    COMMAND bash ${PROJECT_SOURCE_DIR}/docker/test.sh --prebuilt ${PROJECT_BINARY_DIR})
  # Serial: a killed actor's tiles must move within 2 s, which a loaded machine could blur.
  set_tests_properties(container.compose_scene PROPERTIES LABELS container TIMEOUT 900 RUN_SERIAL TRUE SKIP_RETURN_CODE 77)
endif()
