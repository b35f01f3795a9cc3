# The dashboard's files, copied with uPlot's build into build/web/dist, which
# prserver serves (--http_static_dir; by default this directory). uPlot comes
# from npm with the committed package-lock.json: `npm ci` in web/
# (deploy/setup.sh runs it). Without it the build stops here, saying so.
set(PR_WEB_OUT ${CMAKE_CURRENT_BINARY_DIR}/dist)
set(PR_WEB_OUT ${PR_WEB_OUT} PARENT_SCOPE)
set(UPLOT_DIST ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/uplot/dist)
set(PR_WEB_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/index.html
  ${CMAKE_CURRENT_SOURCE_DIR}/src/app.js
  ${CMAKE_CURRENT_SOURCE_DIR}/src/style.css)
add_custom_command(
  OUTPUT ${PR_WEB_OUT}/index.html ${PR_WEB_OUT}/uPlot.iife.min.js
  COMMAND ${CMAKE_COMMAND} -DUPLOT_DIST=${UPLOT_DIST} -DOUT=${PR_WEB_OUT}
          "-DSOURCES=${PR_WEB_SOURCES}" -P ${CMAKE_CURRENT_SOURCE_DIR}/copy_web.cmake
  DEPENDS ${PR_WEB_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/copy_web.cmake
          ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  VERBATIM
  COMMENT "Copying the dashboard and uPlot into ${PR_WEB_OUT}")
add_custom_target(web ALL DEPENDS ${PR_WEB_OUT}/index.html ${PR_WEB_OUT}/uPlot.iife.min.js)
