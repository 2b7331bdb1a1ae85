packrelax_test(contact DEPS packrelax_contact)
