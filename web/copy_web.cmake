# cmake -DUPLOT_DIST=... -DOUT=... -DSOURCES=a;b;c -P copy_web.cmake
if(NOT EXISTS ${UPLOT_DIST}/uPlot.iife.min.js)
  message(FATAL_ERROR "uPlot is not installed: run `npm ci` in web/ (deploy/setup.sh does; "
                      "the dashboard serves it from build/web/dist, never from a CDN)")
endif()
file(MAKE_DIRECTORY ${OUT})
file(COPY ${SOURCES} ${UPLOT_DIST}/uPlot.iife.min.js ${UPLOT_DIST}/uPlot.min.css DESTINATION ${OUT})
