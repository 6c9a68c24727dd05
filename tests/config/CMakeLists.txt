# The services' shared configuration reader.
set(CLEARCERT_TEST_LABELS no_recordings)
clearcert_add_test(NAME config_yaml_section_test SOURCES yaml_section_test.cpp
                   LIBS clearcert_config)
