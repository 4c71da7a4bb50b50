# The man pages (roff, man(7) macros) are installed as they are, to share/man/man1.
include(GNUInstallDirs)
file(GLOB SKL_MAN_PAGES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.1)
install(FILES ${SKL_MAN_PAGES} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
